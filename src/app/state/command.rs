//! What panels, the viewport and the menu ask the state to do. They push [`Command`]s; one
//! place, [`AppState::apply`](super::AppState::apply), carries them out, and
//! [`Command::changes_scene`] says which ones change what the viewport shows, so that no call
//! site has to remember to rebuild it.

use std::path::PathBuf;

use glam::DVec3;

use super::data::DataSource;
use super::sampling::{ConstraintInput, GallerySource};
use super::view::{Compare, DrawOptions};
use crate::app::dialogs::DialogAction;
use crate::app::jobs::JobKind;
use crate::app::scene::Pick;
use crate::database::Rule;
use crate::reduce::Method;

/// One change to the explorer's state.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    // ---- data ---------------------------------------------------------------------------
    /// Loads a data source in the background (the current data stays until it is ready).
    Open(DataSource),
    /// Cuts the current primitive (or every group of opened files) by another rule.
    SetRule(Rule),
    SelectPrimitive(usize),
    /// Selects one clip, or toggles it into the selection with `add`.
    SelectClip {
        clip: usize,
        add: bool,
    },
    SelectClips(Vec<usize>),
    SetFilter(String),
    /// The playhead back to the first frame, playing.
    PlayFromStart,
    /// Plays the first selected clip's whole source take.
    PlayTake,
    CloseTake,
    // ---- models -------------------------------------------------------------------------
    SetMethod(Method),
    SetDims(usize),
    SetSfpcaStart(crate::reduce::SfpcaStart),
    BuildModel,
    ComputeCurves,
    SetCurvesGplvm(bool),
    /// Largest dims of the error curves.
    SetCurvesMaxDims(usize),
    // ---- latent maps --------------------------------------------------------------------
    ComputeLatent,
    // ---- view ---------------------------------------------------------------------------
    SetCompare(Compare),
    SetColorByError(bool),
    SetShowSample(bool),
    SetFollowRoot(bool),
    SetFollowShot(bool),
    SetShowLog(bool),
    /// The viewport's toolbar: shaded or wireframe, trails, onion skin, in place, contacts
    /// (drawn from the scene each frame; nothing to rebuild).
    SetDrawOptions(DrawOptions),
    // ---- sampling and gallery -----------------------------------------------------------
    SetComponent(Option<usize>),
    /// The sliders' latent vector, in standard deviations.
    SetLatent(Vec<f64>),
    RandomSample,
    ResetSample,
    SetSeed(u64),
    SetSampleCount(usize),
    SetConstraint(ConstraintInput),
    /// The constraint target moved in the viewport.
    SetTarget([f64; 3]),
    Synthesize,
    SetFootLock(bool),
    /// Shows a gallery of `count` clips from `source` (samples from the sampler's seed).
    ShowGallery {
        source: GallerySource,
        count: usize,
    },
    HideGallery,
    // ---- walk ---------------------------------------------------------------------------
    SetPathMode(bool),
    SetWaypoints(Vec<DVec3>),
    /// The waypoints while one is dragged: the walk is re-solved live.
    DragWaypoints(Vec<DVec3>),
    /// Scene actions after the walk: a reach (target where the walk ends), a stand.
    AddReach,
    AddStand,
    RemoveAfterWalk(usize),
    /// Moves an action after the walk one place earlier.
    MoveAfterWalkUp(usize),
    SetStandSeconds(usize, f64),
    /// The reach whose target ctrl-drag moves.
    SelectReach(Option<usize>),
    /// The selected reach's target while it is dragged: the scene is re-solved live.
    DragReachTarget(DVec3),
    SynthesizeWalk,
    ShowWalk(bool),
    // ---- files --------------------------------------------------------------------------
    SetExportDir(String),
    /// The current sample into a folder (its file named after the model and seed).
    ExportSampleInto(PathBuf),
    ExportSampleTo(PathBuf),
    /// N random samples into a folder.
    ExportRandom(PathBuf),
    ExportGallery(PathBuf),
    ExportWalk(PathBuf),
    SaveModel(PathBuf),
    LoadModel(PathBuf),
    /// Read a character (BVH); every export and the walk shown are then on it.
    LoadCharacter(PathBuf),
    /// Back to the captures' own skeleton.
    ClearCharacter,
    SaveDatabase(PathBuf),
    OpenDialog(DialogAction),
    // ---- viewport and jobs --------------------------------------------------------------
    /// A click on an actor: a clip is selected, a gallery sample becomes the sample.
    Pick(Pick),
    Cancel(JobKind),
    CancelAll,
}

impl Command {
    /// Whether carrying out the command can change what the viewport shows (the scene is
    /// then rebuilt; the jobs a command starts change the scene when they finish, which
    /// [`AppState::tick`](super::AppState::tick) knows).
    pub fn changes_scene(&self) -> bool {
        use Command::*;
        match self {
            SelectPrimitive(_) | SelectClip { .. } | SelectClips(_) | CloseTake => true,
            SetMethod(_) | SetDims(_) | SetSfpcaStart(_) => true,
            SetCompare(_) | SetColorByError(_) | SetShowSample(_) => true,
            SetComponent(_) | SetLatent(_) | RandomSample | ResetSample | SetFootLock(_) => true,
            ShowGallery { .. } | HideGallery | ShowWalk(_) | Pick(_) => true,
            // The character shows in the viewport (loading one changes it when it finishes).
            ClearCharacter => true,
            LoadCharacter(_) => false,
            // The gallery of clips follows the filter.
            SetFilter(_) => true,
            // The path is drawn from the walk part; the walk shown does not change.
            SetWaypoints(_) | SetPathMode(_) | DragWaypoints(_) => false,
            AddReach | AddStand | RemoveAfterWalk(_) | MoveAfterWalkUp(_) => false,
            SetStandSeconds(..) | SelectReach(_) | DragReachTarget(_) => false,
            Open(_) | SetRule(_) | PlayTake | BuildModel | ComputeCurves | SetCurvesGplvm(_) => {
                false
            }
            SetCurvesMaxDims(_) => false,
            ComputeLatent | SetFollowRoot(_) | SetFollowShot(_) | SetShowLog(_)
            | SetDrawOptions(_) => false,
            SetSeed(_) | SetSampleCount(_) | PlayFromStart => false,
            SetConstraint(_) | SetTarget(_) | Synthesize | SynthesizeWalk => false,
            SetExportDir(_) | ExportSampleInto(_) | ExportSampleTo(_) | ExportRandom(_) => false,
            ExportGallery(_) | ExportWalk(_) | SaveModel(_) | LoadModel(_) => false,
            SaveDatabase(_) | OpenDialog(_) | Cancel(_) | CancelAll => false,
        }
    }
}

/// The part of the explorer a command is about; [`AppState::apply`](super::AppState::apply)
/// carries each group out in its own function.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum CommandGroup {
    /// Data, clips and playback.
    Data,
    /// Models, error curves, latent maps and view settings.
    Models,
    /// Sampling, synthesis and the gallery.
    Sampling,
    /// The walk and what follows it.
    Walk,
    /// Files, dialogs, picks and jobs.
    Files,
}

impl Command {
    /// The command's group (an exhaustive match: a new command must be given one).
    pub(super) fn group(&self) -> CommandGroup {
        match self {
            Command::Open { .. }
            | Command::SetRule { .. }
            | Command::SelectPrimitive { .. }
            | Command::SelectClip { .. }
            | Command::SelectClips { .. }
            | Command::SetFilter { .. }
            | Command::PlayFromStart
            | Command::PlayTake
            | Command::CloseTake => CommandGroup::Data,
            Command::SetMethod { .. }
            | Command::SetDims { .. }
            | Command::SetSfpcaStart { .. }
            | Command::BuildModel
            | Command::ComputeCurves
            | Command::SetCurvesGplvm { .. }
            | Command::SetCurvesMaxDims { .. }
            | Command::ComputeLatent
            | Command::SetCompare { .. }
            | Command::SetColorByError { .. }
            | Command::SetShowSample { .. }
            | Command::SetFollowRoot { .. }
            | Command::SetFollowShot { .. }
            | Command::SetShowLog { .. }
            | Command::SetDrawOptions { .. } => CommandGroup::Models,
            Command::SetComponent { .. }
            | Command::SetLatent { .. }
            | Command::RandomSample
            | Command::ResetSample
            | Command::SetSeed { .. }
            | Command::SetSampleCount { .. }
            | Command::SetConstraint { .. }
            | Command::SetTarget { .. }
            | Command::Synthesize
            | Command::SetFootLock { .. }
            | Command::ShowGallery { .. }
            | Command::HideGallery => CommandGroup::Sampling,
            Command::SetPathMode { .. }
            | Command::SetWaypoints { .. }
            | Command::DragWaypoints { .. }
            | Command::AddReach
            | Command::AddStand
            | Command::RemoveAfterWalk { .. }
            | Command::MoveAfterWalkUp { .. }
            | Command::SetStandSeconds { .. }
            | Command::SelectReach { .. }
            | Command::DragReachTarget { .. }
            | Command::SynthesizeWalk
            | Command::ShowWalk { .. } => CommandGroup::Walk,
            Command::SetExportDir { .. }
            | Command::ExportSampleInto { .. }
            | Command::ExportSampleTo { .. }
            | Command::ExportRandom { .. }
            | Command::ExportGallery { .. }
            | Command::ExportWalk { .. }
            | Command::SaveModel { .. }
            | Command::LoadModel { .. }
            | Command::LoadCharacter { .. }
            | Command::ClearCharacter
            | Command::SaveDatabase { .. }
            | Command::OpenDialog { .. }
            | Command::Pick { .. }
            | Command::Cancel { .. }
            | Command::CancelAll => CommandGroup::Files,
        }
    }
}
