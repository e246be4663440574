"""GPy's `infer_newX` on a model at parameters saved by the peer (`gplvm_peer.py
--save-params`), for new observations made from the saved ones, so that our projection of new
clips can be compared with GPy's on the same model.

Usage: gplvm_infer.py SAVED.npz OUT.npz [--points 6]
New observations: the midpoints of clips (2i, 2i + 1) and the first clip moved by a tenth of
the observations' spread, in the saved (centred) coordinates. Each is inferred on its own, as
our projection does. OUT.npz holds Y_new, GPy's optimum (X_mean, X_variance) and its bound
there (`bound`, larger is better), and the bound at GPy's starting point (`bound_start`).
"""
import argparse
import sys

import numpy as np
import GPy
from GPy.inference.latent_function_inference.inferenceX import infer_newX


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('saved'); ap.add_argument('out')
    ap.add_argument('--points', type=int, default=6)
    a = ap.parse_args()
    s = np.load(a.saved)
    Y = s['Y']; X = s['X_mean']; S = s['X_variance']; Z = s['Z']
    n, q = X.shape
    kern = GPy.kern.RBF(q, ARD=True) + GPy.kern.White(q)
    # The plain Bayesian GPLVM: the prior changes the training objective, not the posterior
    # that inference uses (it depends on q(X), Z, the kernel and the noise only).
    m = GPy.models.BayesianGPLVM(Y, q, X=X.copy(), X_variance=S.copy(), Z=Z.copy(), kernel=kern,
                                 num_inducing=Z.shape[0])
    m.kern.rbf.variance = float(s['rbf_variance'].item())
    m.kern.rbf.lengthscale = s['lengthscale']
    m.kern.white.variance = float(s['white_variance'].item())
    m.likelihood.variance = float(s['noise_variance'].item())
    bound = float(np.asarray(m.log_likelihood()).item())
    saved = float(s['log_likelihood_bound'])
    if abs(bound - saved) > 1e-9 * abs(saved):
        sys.exit(f'the rebuilt model is not at the saved parameters: bound {bound} against {saved}')
    k = min(a.points, n // 2)
    new = [(Y[2 * i] + Y[2 * i + 1]) / 2 for i in range(k - 1)]
    new.append(Y[0] + 0.1 * Y.std(0))
    new = np.array(new)
    means, variances, bounds, starts = [], [], [], []
    for y in new:
        x, infr = infer_newX(m, y[None, :], optimize=False)
        starts.append(float(infr.log_likelihood()))
        infr.optimize()
        means.append(infr.X.mean.values[0].copy())
        variances.append(infr.X.variance.values[0].copy())
        bounds.append(float(infr.log_likelihood()))
    np.savez(a.out, Y_new=new, X_mean=np.array(means), X_variance=np.array(variances),
             bound=np.array(bounds), bound_start=np.array(starts))
    print(f'{len(new)} points: GPy bound {np.round(bounds, 3).tolist()}')


if __name__ == '__main__':
    main()
