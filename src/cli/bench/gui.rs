//! `bench gui`: UI frame times of the explorer on the demo (clips, reconstructions, the
//! gallery, during a t-SNE, a take on a skinned glTF character) and, optionally, switching
//! primitives on a database.

use crate::cli::CliResult;

/// What `bench gui` measures.
pub struct GuiBench<'a> {
    pub skeletons: usize,
    pub frames: usize,
    pub gallery: usize,
    pub during_tsne: usize,
    pub database: Option<&'a std::path::Path>,
    pub switch_every: usize,
    pub gallery_database: &'a str,
    pub gallery_switch_every: usize,
    pub character_vertices: usize,
}

/// Prints the frame times of each layout and switching case.
pub fn bench_gui(b: &GuiBench<'_>) -> CliResult {
    use crate::app::bench::Layout;
    let mut runs = vec![
        (Layout::Clips(b.skeletons), None),
        (Layout::ClipsAndReconstructions(b.skeletons), None),
        (Layout::Gallery(b.gallery), None),
    ];
    if b.during_tsne > 0 {
        runs.push((Layout::Clips(b.skeletons), Some(b.during_tsne)));
    }
    if b.character_vertices > 0 {
        runs.push((Layout::Character(b.character_vertices), None));
    }
    for (layout, tsne) in runs {
        let t = crate::app::bench::frame_times(layout, b.frames, tsne)?;
        let during = match (tsne, t.tsne_running_to_the_end) {
            (Some(n), Some(running)) => format!(
                ", during a t-SNE of {n} points (still running at the last frame: {})",
                if running { "yes" } else { "no" }
            ),
            _ => String::new(),
        };
        let cpu = t.cpu_mean_ms.map_or(String::new(), |c| {
            format!("; UI-thread CPU {c:.2} ms per frame")
        });
        println!(
            "UI frame with {} animated skeletons ({}{during}): mean {:.2} ms, p95 {:.2} ms, max {:.2} ms over {} frames{cpu}; {} capsules, {} shadows, {} line vertices, {} skinned mesh vertices in {} draw calls (CPU: egui pass + viewport batches + tessellation)",
            t.skeletons,
            layout.describe(),
            t.mean_ms,
            t.p95_ms,
            t.max_ms,
            t.frames,
            t.capsules,
            t.shadows,
            t.line_vertices,
            t.skinned_vertices,
            t.draw_calls,
        );
    }
    if let Some(database) = b.database {
        let (t, primitives) =
            crate::app::bench::switching_frame_times(database, b.frames, b.switch_every)?;
        let cpu = t.cpu_mean_ms.map_or(String::new(), |c| {
            format!("; UI-thread CPU {c:.2} ms per frame")
        });
        println!(
            "UI frame on {} switching among {primitives} primitives every {} frames: mean {:.2} ms, p95 {:.2} ms, max {:.2} ms over {} frames{cpu}",
            database.display(),
            b.switch_every.max(1),
            t.mean_ms,
            t.p95_ms,
            t.max_ms,
            t.frames,
        );
    }
    if b.gallery_database != "none" {
        let path = std::path::Path::new(b.gallery_database);
        let (t, primitives) = crate::app::bench::gallery_switching_frame_times(
            path,
            b.frames,
            b.gallery_switch_every,
            b.gallery,
        )?;
        let cpu = t.cpu_mean_ms.map_or(String::new(), |c| {
            format!("; UI-thread CPU {c:.2} ms per frame")
        });
        println!(
            "UI frame on {} with a gallery of {} / {} samples, primitive ({primitives}) and gallery size switched every {} frames: mean {:.2} ms, p95 {:.2} ms, max {:.2} ms over {} frames{cpu}",
            path.display(),
            b.gallery,
            (b.gallery / 4).max(1),
            b.gallery_switch_every.max(1),
            t.mean_ms,
            t.p95_ms,
            t.max_ms,
            t.frames,
        );
    }
    Ok(())
}
