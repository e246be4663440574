//! Native file dialogs (rfd, through the desktop portal) on a background thread, so the UI
//! keeps drawing while one is open.

use std::path::PathBuf;

use super::jobs::{Finished, JobKind, JobRegistry, Ticket};

/// What the picked paths are for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DialogAction {
    OpenFiles,
    OpenFolder,
    OpenDatabase,
    SaveDatabase,
    ExportSample,
    ExportRandom,
    ExportGallery,
    ExportWalk,
    SaveModel,
    LoadModel,
    OpenCharacter,
}

/// Opens the dialog for `action`; `done` gets the chosen paths (empty if cancelled).
pub fn open<S: 'static>(
    action: DialogAction,
    jobs: &JobRegistry,
    done: impl FnOnce(&mut S, Finished<Vec<PathBuf>>) + Send + 'static,
) -> Ticket {
    let work = move |_: &super::jobs::JobProgress| {
        let d = rfd::FileDialog::new();
        let paths = match action {
            DialogAction::OpenFiles => d
                .add_filter("BVH", &["bvh"])
                .pick_files()
                .unwrap_or_default(),
            DialogAction::OpenFolder | DialogAction::ExportRandom | DialogAction::ExportGallery => {
                d.pick_folder().into_iter().collect()
            }
            DialogAction::OpenDatabase => d
                .add_filter("database description", &["toml"])
                .pick_file()
                .into_iter()
                .collect(),
            DialogAction::SaveDatabase => d
                .add_filter("database description", &["toml"])
                .set_file_name("database.toml")
                .save_file()
                .into_iter()
                .collect(),
            DialogAction::OpenCharacter => d
                .add_filter("character (BVH, glTF)", &["bvh", "glb", "gltf"])
                .pick_file()
                .into_iter()
                .collect(),
            DialogAction::ExportSample => d
                .add_filter("BVH", &["bvh"])
                .add_filter("glTF binary", &["glb"])
                .set_file_name("sample.bvh")
                .save_file()
                .into_iter()
                .collect(),
            DialogAction::ExportWalk => d
                .add_filter("BVH", &["bvh"])
                .add_filter("glTF binary", &["glb"])
                .set_file_name("walk.bvh")
                .save_file()
                .into_iter()
                .collect(),
            DialogAction::SaveModel => d
                .add_filter("motion model", &[crate::stats::MODEL_EXTENSION])
                .set_file_name(format!("model.{}", crate::stats::MODEL_EXTENSION))
                .save_file()
                .into_iter()
                .collect(),
            DialogAction::LoadModel => d
                .add_filter("motion model", &[crate::stats::MODEL_EXTENSION])
                .pick_file()
                .into_iter()
                .collect(),
        };
        Ok(paths)
    };
    jobs.spawn_for(JobKind::Dialog, "file dialog", work, done)
}
