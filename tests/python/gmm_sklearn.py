"""Fits scikit-learn's GaussianMixture (full covariance) to an (n, d) .npy array and prints the
mean log-likelihood per point as JSON.  Usage: python gmm_sklearn.py DATA.npy K REG_COVAR"""
import json
import sys

import numpy as np
from sklearn.mixture import GaussianMixture

x = np.load(sys.argv[1])
k, reg = int(sys.argv[2]), float(sys.argv[3])
g = GaussianMixture(k, covariance_type="full", reg_covar=reg, n_init=10, max_iter=1000,
                    tol=1e-8, random_state=0).fit(x)
print(json.dumps({"mean_log_likelihood": float(g.score(x)), "bic": float(g.bic(x))}))
