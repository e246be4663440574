//! View settings: how the viewport shows the clips (layout, overlays, the camera following
//! the shot).

/// Original vs reconstruction layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Compare {
    Off,
    Overlay,
    SideBySide,
    /// The first selected clip and its reconstruction by every method built at the same
    /// dims, in a row ("compare scalings").
    Methods,
}

/// How the skeletons are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DrawOptions {
    /// Bones as one-pixel lines with joint crosses instead of shaded capsules.
    pub wireframe: bool,
    /// Trails of the root, hands and feet over the clip.
    pub trails: bool,
    /// Ghost poses every few frames, fading with their distance in time.
    pub onion: bool,
    /// Root motion removed: every actor stays over its own place.
    pub in_place: bool,
    /// Feet in contact highlighted (the segmenter's contact rule).
    pub contacts: bool,
    /// On a glTF character: its skinned mesh, its bones, or both.
    pub body: BodyShown,
}

/// What is drawn of an actor on a glTF character with meshes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BodyShown {
    /// The character's skinned mesh.
    #[default]
    Mesh,
    /// The skeleton's bones (capsules), as for every other actor.
    Bones,
    /// The mesh with the bones inside it.
    Both,
}

impl Default for DrawOptions {
    fn default() -> Self {
        DrawOptions {
            wireframe: false,
            trails: false,
            onion: false,
            in_place: false,
            contacts: true,
            body: BodyShown::Mesh,
        }
    }
}

/// View options (plain settings: the commands that change them say what is rebuilt).
#[derive(Clone, Debug, PartialEq)]
pub struct ViewSettings {
    pub compare: Compare,
    pub color_by_error: bool,
    pub follow_root: bool,
    /// The camera follows the root of a walk or scene while it is shown, whatever
    /// `follow_root` says (on by default: a walk leaves any fixed view within a few steps).
    pub follow_shot: bool,
    pub show_sample: bool,
    pub show_log: bool,
    /// How the skeletons are drawn (shaded or wireframe, trails, onion skin, in place).
    pub draw: DrawOptions,
    /// The camera should frame the scene once it is shown (a new walk, say).
    pub frame_request: bool,
}

impl Default for ViewSettings {
    fn default() -> ViewSettings {
        ViewSettings {
            compare: Compare::Overlay,
            color_by_error: true,
            follow_root: false,
            follow_shot: true,
            show_sample: true,
            show_log: true,
            draw: DrawOptions::default(),
            frame_request: false,
        }
    }
}
