//! `bench sfpca`: the seconds of one eq. 7 objective evaluation, with and without its
//! gradient, per dims or per count of clips.

use std::time::Instant;

use crate::cli::CliResult;

/// The fastest of `repeat` SFPCA evaluations at `w`, in seconds.
fn best_time(
    objective: &crate::reduce::SfpcaObjective<'_>,
    w: &[f64],
    gradient: bool,
    repeat: usize,
) -> anyhow::Result<f64> {
    let mut best = f64::INFINITY;
    for _ in 0..repeat.max(1) {
        let t = Instant::now();
        objective.evaluate(w, gradient)?;
        best = best.min(t.elapsed().as_secs_f64());
    }
    Ok(best)
}

/// Seconds of one SFPCA objective + gradient evaluation per clip count (the growth
/// check: cost ∝ N means 4× from 1,000 to 4,000 clips).
pub(super) fn bench_sfpca_growth(
    db: &std::path::Path,
    primitive: &str,
    dims: &[usize],
    clips: &[usize],
    repeat: usize,
) -> CliResult {
    use crate::reduce::{FunctionalSet, sfpca_objective};
    let (db, _) = crate::cli::database::prepare(db, &crate::cli::database::CacheArgs::default())?;
    let p = db.primitive(primitive)?;
    let base = FunctionalSet::from_primitive(p, None);
    println!(
        "SFPCA cost growth on {} / {}: {} distinct clips repeated cyclically, K = {}, D = {}, \
         M = K·D = {}, {} threads; best of {repeat}",
        db.name,
        p.name,
        base.len(),
        base.basis_size(),
        base.dims,
        base.basis_size() * base.dims,
        rayon::current_num_threads()
    );
    println!(
        "{:>7} {:>5} {:>14} {:>20} {:>16}",
        "clips", "dims", "objective ms", "objective+grad ms", "growth vs prev"
    );
    let w = vec![1.0; base.dims];
    for &d in dims {
        let mut previous: Option<(usize, f64)> = None;
        for &n in clips {
            let indices: Vec<usize> = (0..n).map(|i| i % base.len()).collect();
            let set = base.subset(&indices);
            let objective = sfpca_objective(&set, d);
            let (value, full) = (
                best_time(&objective, &w, false, repeat)?,
                best_time(&objective, &w, true, repeat)?,
            );
            let growth = previous.map_or(String::from("-"), |(pn, pt)| {
                format!("{:.2}× for {:.2}× clips", full / pt, n as f64 / pn as f64)
            });
            println!(
                "{n:>7} {d:>5} {:>14.2} {:>20.2} {:>16}",
                value * 1e3,
                full * 1e3,
                growth
            );
            previous = Some((n, full));
        }
    }
    Ok(())
}

pub(super) fn bench_sfpca(
    db: &std::path::Path,
    primitive: &str,
    dims: &[usize],
    repeat: usize,
) -> CliResult {
    use crate::progress::NoProgress;
    use crate::reduce::{FunctionalSet, Method, ReductionParams, sfpca_objective};
    let (db, _) = crate::cli::database::prepare(db, &crate::cli::database::CacheArgs::default())?;
    let p = db.primitive(primitive)?;
    let set = FunctionalSet::from_primitive(p, None);
    println!(
        "SFPCA on {} / {}: {} clips, T = {}, K = {}, D = {}, {} threads",
        db.name,
        p.name,
        set.len(),
        set.frames(),
        set.basis_size(),
        set.dims,
        rayon::current_num_threads()
    );
    let w = vec![1.0; set.dims];
    for &d in dims {
        let objective = sfpca_objective(&set, d);
        let value = best_time(&objective, &w, false, repeat)?;
        let with_gradient = best_time(&objective, &w, true, repeat)?;
        let fitted = ReductionParams::new(Method::Sfpca, d).fit(&set, &NoProgress)?;
        let report = fitted
            .sfpca_report()
            .ok_or_else(|| anyhow::Error::msg("SFPCA fits report"))?;
        println!(
            "dims {d:>3}: objective {:.3} ms, objective + gradient {:.3} ms (best of {repeat}); \
             fit {:.3} s, {} iterations, {} evaluations, objective {:.6} -> {:.6} ({}; from {}, kept {})",
            value * 1e3,
            with_gradient * 1e3,
            report.seconds,
            report.iterations,
            report.evaluations,
            report.objective_initial,
            report.objective,
            report.message,
            report.start.name(),
            report.kept.name()
        );
    }
    Ok(())
}
