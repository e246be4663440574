//! What every command that writes a take shares: `--fps` (resampling before writing), `--mesh`
//! (the `.glb` figure), `--character` (retargeting onto the animator's rig), and the format by
//! the output's extension.

use std::path::{Path, PathBuf};

use crate::bvh::Bvh;
use crate::export::{ExportOptions, GlbOptions, write_take};
use crate::motion::retarget::{Character, RestPose, onto_character};
use crate::motion::{Take, Units};

/// Output options of a written take.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct OutputArgs {
    /// Write at this frame rate (frames per second; the duration is kept).
    #[arg(long, allow_hyphen_values = true)]
    pub fps: Option<f64>,
    /// What a `.glb` shows the motion on: the glTF character's own meshes (`character`, the
    /// default with such a character), a skinned capsule per bone (`capsules`, the default
    /// otherwise; `on` is its old name), or the skeleton alone (`off`).
    #[arg(long, value_parser = ["character", "capsules", "off", "on"])]
    pub mesh: Option<String>,
}

impl OutputArgs {
    /// Checks the options before any work is done.
    pub fn check(&self) -> anyhow::Result<()> {
        match self.fps {
            Some(f) if !(f.is_finite() && f > 0.0) => Err(anyhow::anyhow!(
                "--fps {f}: expected a positive number of frames per second"
            )),
            _ => Ok(()),
        }
    }
}

/// The animator's character for `sample` and `synthesize`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct CharacterOption {
    /// Retarget the output onto this character before writing: a BVH file whose hierarchy and
    /// offsets define the rig, or a glTF character (`.glb`, `.gltf`) with its skin and meshes.
    #[arg(long)]
    pub character: Option<PathBuf>,
    #[command(flatten)]
    pub read: CharacterArgs,
}

impl CharacterOption {
    /// The character, read once.
    pub fn load(&self) -> anyhow::Result<Option<Character>> {
        self.character
            .as_ref()
            .map(|p| read_character(p, &self.read))
            .transpose()
    }
}

/// Retargets `take` onto `character` (when given).
pub fn on_character(take: Take, character: Option<&Character>) -> anyhow::Result<Take> {
    match character {
        None => Ok(take),
        Some(_) => onto_character(&take, character)
            .map_err(|e| anyhow::anyhow!("retargeting onto the character: {e}")),
    }
}

/// Resamples (with `--fps`) and writes a take in the format of `path`'s extension (a `.glb`
/// onto a glTF character's own asset where `--mesh` asks for it); returns the take as written.
pub fn write_output(
    take: &Take,
    path: &Path,
    args: &OutputArgs,
    character: Option<&Character>,
) -> anyhow::Result<Take> {
    args.check()?;
    let body = character
        .and_then(|c| c.body.clone())
        .filter(|b| b.asset.has_meshes());
    let (capsules, body) = match args.mesh.as_deref() {
        Some("character") => match body {
            Some(b) => (false, Some(b)),
            None => {
                return Err(anyhow::anyhow!(
                    "--mesh character: the character has no meshes of its own (a BVH character, \
                     or a glTF without meshes); use --mesh capsules or off"
                ));
            }
        },
        Some("capsules" | "on") => (true, None),
        Some(_) => (false, None),
        None => (body.is_none(), body),
    };
    let take = match args.fps {
        Some(fps) => take
            .resampled(fps)
            .map_err(|e| anyhow::anyhow!("--fps: {e}"))?,
        None => take.clone(),
    };
    let options = ExportOptions {
        glb: GlbOptions { mesh: capsules },
        body,
    };
    write_take(&take, path, &options)?;
    Ok(take)
}

/// How a character file is read (shared by `retarget`, `sample` and `synthesize`).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct CharacterArgs {
    /// The character's rest pose: every rotation zero, or the file's first frame.
    #[arg(long, default_value = "zero", value_parser = ["zero", "first-frame"])]
    pub rest: String,
    /// The character's length units where they cannot be guessed (m, cm, mm, in, cmu).
    #[arg(long)]
    pub units: Option<String>,
}

/// Reads a BVH file as a take (a static `joint_Root` above moving hips re-rooted).
pub(super) fn read_take(path: &Path) -> anyhow::Result<Take> {
    let bvh = Bvh::from_path(path)?;
    let take = Take::from_bvh(&bvh).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    Ok(take.promote_moving_child_root().unwrap_or(take))
}

/// Reads a character file (BVH or glTF), printing on stderr what the user should know about
/// how it was read.
pub(super) fn read_character(path: &Path, args: &CharacterArgs) -> anyhow::Result<Character> {
    let units = args
        .units
        .as_ref()
        .map(|u| {
            Units::from_short_name(u)
                .filter(|u| *u != Units::Unknown)
                .ok_or_else(|| anyhow::anyhow!("--units {u}: expected m, cm, mm, in or cmu"))
        })
        .transpose()?;
    let rest = if args.rest == "first-frame" {
        RestPose::FirstFrame
    } else {
        RestPose::Zero
    };
    let character = Character::read(path, rest, units)?;
    for note in character.notes() {
        eprintln!("warning: {}: {note}", path.display());
    }
    Ok(character)
}
