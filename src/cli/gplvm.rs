//! `evaluate-npz --gplvm-params`: our DP-Bayesian GPLVM objective at parameters saved by the
//! GPy peer (`../shared/peer/gplvm_peer.py --save-params`), beside GPy's own value; and
//! `bench gplvm`.

use std::path::Path;

use super::CliResult;
use crate::reduce::gplvm::{DiscriminativePrior, GplvmParameters, Observations, objective};

type Npz = npyz::npz::NpzArchive<std::io::BufReader<std::fs::File>>;

fn array(npz: &mut Npz, path: &Path, name: &str) -> Result<(Vec<u64>, Vec<f64>), String> {
    let arr = npz
        .by_name(name)
        .map_err(|e| format!("{}: {name}: {e}", path.display()))?
        .ok_or_else(|| format!("{}: no array `{name}`", path.display()))?;
    let shape = arr.shape().to_vec();
    let data = match arr.dtype() {
        npyz::DType::Plain(t) if t.type_char() == npyz::TypeChar::Int && t.size_field() == 4 => arr
            .into_vec::<i32>()
            .map(|v| v.into_iter().map(f64::from).collect())
            .map_err(|e| format!("{}: {name}: {e}", path.display()))?,
        npyz::DType::Plain(t) if t.type_char() == npyz::TypeChar::Int => arr
            .into_vec::<i64>()
            .map(|v| v.into_iter().map(|x| x as f64).collect())
            .map_err(|e| format!("{}: {name}: {e}", path.display()))?,
        _ => arr
            .into_vec::<f64>()
            .map_err(|e| format!("{}: {name}: {e}", path.display()))?,
    };
    Ok((shape, data))
}

fn scalar(npz: &mut Npz, path: &Path, name: &str) -> Result<f64, String> {
    let (_, v) = array(npz, path, name)?;
    v.first()
        .copied()
        .ok_or_else(|| format!("{}: `{name}` is empty", path.display()))
}

/// Prints `{"ours", "gpy", "relative_difference"}` for the saved parameters.
pub fn compare_at_saved_parameters(path: &Path) -> CliResult {
    let mut npz = Npz::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let (yshape, y) = array(&mut npz, path, "Y")?;
    let (xshape, mean) = array(&mut npz, path, "X_mean")?;
    let (_, variance) = array(&mut npz, path, "X_variance")?;
    let (_, inducing) = array(&mut npz, path, "Z")?;
    let (_, lengthscale) = array(&mut npz, path, "lengthscale")?;
    let (_, labels) = array(&mut npz, path, "labels")?;
    let (_, lamda) = array(&mut npz, path, "lamda")?;
    let rbf_variance = scalar(&mut npz, path, "rbf_variance")?;
    let white_variance = scalar(&mut npz, path, "white_variance")?;
    let noise_variance = scalar(&mut npz, path, "noise_variance")?;
    let sigma2 = scalar(&mut npz, path, "sigma2")?;
    let gpy = scalar(&mut npz, path, "objective")?;
    if yshape.len() != 2 || xshape.len() != 2 || xshape[0] != yshape[0] {
        return Err(format!(
            "{}: Y must be (N, P) and X_mean (N, Q); got {yshape:?} and {xshape:?}",
            path.display()
        )
        .into());
    }
    let (n, p, q) = (yshape[0] as usize, yshape[1] as usize, xshape[1] as usize);
    let params = GplvmParameters {
        dims: q,
        mean,
        variance,
        inducing,
        rbf_variance,
        lengthscale: if lengthscale.len() == 1 {
            vec![lengthscale[0]; q]
        } else {
            lengthscale
        },
        white_variance,
        noise_variance,
    };
    let obs = Observations::new(&y, n, p);
    let prior = DiscriminativePrior {
        labels: labels.iter().map(|&l| l as usize).collect(),
        sigma2,
    };
    let with_prior = (!lamda.is_empty()).then_some((&prior, lamda.as_slice()));
    let ours = objective(&obs, &params, with_prior, None)?;
    let json = serde_json::json!({
        "ours": ours,
        "gpy": gpy,
        "relative_difference": (ours - gpy).abs() / gpy.abs().max(1e-300),
    });
    println!("{}", serde_json::to_string_pretty(&json)?);
    Ok(())
}

/// Mean joint distance (file units) between each clip and its GPLVM reconstruction from its
/// latent mean.
fn training_joint_error(
    set: &crate::reduce::FunctionalSet,
    fitted: &crate::reduce::gplvm::FittedGplvm,
) -> f64 {
    let (q, d, t) = (fitted.dims(), set.dims, set.frames());
    let j = set.skeleton.num_joints();
    let mut a = vec![glam::DVec3::ZERO; j];
    let mut b = vec![glam::DVec3::ZERO; j];
    let mut sum = 0.0;
    for n in 0..set.len() {
        let c = fitted.back_project(&fitted.params.mean[n * q..(n + 1) * q]);
        let rec = set.fitter.evaluate(&c, d);
        let orig = set.curves(n);
        for f in 0..t {
            crate::motion::features::frame_positions(
                &set.skeleton,
                &orig[f * d..(f + 1) * d],
                &mut a,
            );
            crate::motion::features::frame_positions(
                &set.skeleton,
                &rec[f * d..(f + 1) * d],
                &mut b,
            );
            sum += a.iter().zip(&b).map(|(x, y)| x.distance(*y)).sum::<f64>();
        }
    }
    sum / (set.len() * t * j) as f64
}

pub fn bench_gplvm(db: &Path, primitive: &str, dims: &[usize], max_iterations: usize) -> CliResult {
    let (db, _) = super::database::prepare(db, &super::database::CacheArgs::default())?;
    let p = db.primitive(primitive)?;
    let set = crate::reduce::FunctionalSet::from_primitive(p, None);
    println!(
        "{primitive}: {} clips, K = {}, {} observed dims; one thread",
        set.len(),
        set.basis_size(),
        set.basis_size() * set.dims
    );
    println!(
        "{:>5} {:>16} {:>16} {:>6} {:>6} {:>9} {:>12}",
        "dims", "objective_start", "objective", "iters", "evals", "seconds", "joint_error"
    );
    let settings = crate::reduce::gplvm::GplvmParams {
        max_iterations,
        ..Default::default()
    };
    for &q in dims {
        let fitted =
            crate::reduce::gplvm::fit_gplvm(&set, q, &settings, &crate::progress::NoProgress)?;
        println!(
            "{q:>5} {:>16.3} {:>16.3} {:>6} {:>6} {:>9.2} {:>12.3}",
            fitted.objective_initial,
            fitted.objective,
            fitted.iterations,
            fitted.evaluations,
            fitted.seconds,
            training_joint_error(&set, &fitted)
        );
    }
    Ok(())
}

#[cfg(test)]
mod timing {
    #[test]
    #[ignore]
    fn time_one_evaluation() {
        use crate::reduce::gplvm::*;
        let (n, p, q, m) = (176, 522, 2, 20);
        let y: Vec<f64> = (0..n * p)
            .map(|i| ((i * 7919) % 1000) as f64 / 100.0 - 5.0)
            .collect();
        let obs = Observations::new(&y, n, p);
        let start = initial_parameters(&y, n, p, q, m, 0).unwrap();
        let mut g = vec![0.0; start.len()];
        let t = std::time::Instant::now();
        for _ in 0..20 {
            bound(&obs, &start, Some(&mut g)).unwrap();
        }
        eprintln!(
            "bound+grad: {:.2} ms",
            t.elapsed().as_secs_f64() * 1000.0 / 20.0
        );
        let t = std::time::Instant::now();
        for _ in 0..20 {
            bound(&obs, &start, None).unwrap();
        }
        eprintln!("bound: {:.2} ms", t.elapsed().as_secs_f64() * 1000.0 / 20.0);
    }
}

#[cfg(test)]
mod walk_gradient {
    #[test]
    #[ignore]
    fn objective_gradient_at_gpy_walk_optimum() {
        use crate::reduce::gplvm::*;
        let path = std::path::Path::new("/tmp/gpy_walk_2.npz");
        let mut npz = super::Npz::open(path).unwrap();
        let (ys, y) = super::array(&mut npz, path, "Y").unwrap();
        let (_, mean) = super::array(&mut npz, path, "X_mean").unwrap();
        let (_, variance) = super::array(&mut npz, path, "X_variance").unwrap();
        let (_, inducing) = super::array(&mut npz, path, "Z").unwrap();
        let (_, lengthscale) = super::array(&mut npz, path, "lengthscale").unwrap();
        let (_, labels) = super::array(&mut npz, path, "labels").unwrap();
        let (_, lamda) = super::array(&mut npz, path, "lamda").unwrap();
        let p = GplvmParameters {
            dims: 2,
            mean,
            variance,
            inducing,
            rbf_variance: super::scalar(&mut npz, path, "rbf_variance").unwrap(),
            lengthscale,
            white_variance: 0.01,
            noise_variance: super::scalar(&mut npz, path, "noise_variance").unwrap(),
        };
        let (n, pp) = (ys[0] as usize, ys[1] as usize);
        let obs = Observations::new(&y, n, pp);
        let prior = DiscriminativePrior {
            labels: labels.iter().map(|&l| l as usize).collect(),
            sigma2: 100.0,
        };
        let mut g = vec![0.0; p.len()];
        let mut gl = vec![0.0; 2];
        objective(&obs, &p, Some((&prior, &lamda)), Some((&mut g, &mut gl))).unwrap();
        let theta = p.to_vector();
        let mut worst: f64 = 0.0;
        for i in (0..theta.len())
            .step_by(7)
            .chain(theta.len() - 5..theta.len())
        {
            let h = 1e-4 * theta[i].abs().max(1e-2);
            let at = |d: f64| {
                let mut t = theta.clone();
                t[i] += d;
                objective(&obs, &p.from_vector(&t), Some((&prior, &lamda)), None).unwrap()
            };
            let num = (at(h) - at(-h)) / (2.0 * h);
            let rel = (num - g[i]).abs() / num.abs().max(g[i].abs()).max(1.0);
            if rel > 1e-4 {
                eprintln!("param {i}: analytic {} numeric {num}", g[i]);
            }
            worst = worst.max(rel);
        }
        eprintln!("worst relative gradient error {worst:e}");
    }
}
