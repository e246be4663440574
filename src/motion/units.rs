//! Length units and up axis: guessed from the poses, overridable by the user.

use glam::DVec3;

/// Why a take cannot be converted to other units ([`super::Take::convert_units`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum UnitsError {
    #[error(
        "cannot convert from {} to {}: the units are unknown (set `units` in a database description)",
        from.short_name(),
        to.short_name()
    )]
    Unknown { from: Units, to: Units },
}

/// Length unit of a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Units {
    Metres,
    Centimetres,
    Millimetres,
    Inches,
    /// The CMU mocap database's unit (about 0.056444 m: standing height about 30 units).
    CmuUnits,
    Unknown,
}

impl Units {
    /// Centimetres per file unit, when known.
    pub fn cm_per_unit(self) -> Option<f64> {
        match self {
            Units::Metres => Some(100.0),
            Units::Centimetres => Some(1.0),
            Units::Millimetres => Some(0.1),
            Units::Inches => Some(2.54),
            Units::CmuUnits => Some(5.6444),
            Units::Unknown => None,
        }
    }

    /// Guess from a standing human height in file units (documented ranges: 0.3–3 m,
    /// 10–45 CMU units, 45–100 inches, 100–300 cm, 1000–3000 mm).
    pub fn guess_from_height(h: f64) -> Units {
        match h {
            h if (0.3..3.0).contains(&h) => Units::Metres,
            h if (10.0..45.0).contains(&h) => Units::CmuUnits,
            h if (45.0..100.0).contains(&h) => Units::Inches,
            h if (100.0..300.0).contains(&h) => Units::Centimetres,
            h if (1000.0..3000.0).contains(&h) => Units::Millimetres,
            _ => Units::Unknown,
        }
    }

    /// Short name used by the CLI (`m`, `cm`, `mm`, `in`, `cmu`, `unknown`).
    pub fn short_name(self) -> &'static str {
        match self {
            Units::Metres => "m",
            Units::Centimetres => "cm",
            Units::Millimetres => "mm",
            Units::Inches => "in",
            Units::CmuUnits => "cmu",
            Units::Unknown => "unknown",
        }
    }

    pub fn from_short_name(s: &str) -> Option<Units> {
        [
            Units::Metres,
            Units::Centimetres,
            Units::Millimetres,
            Units::Inches,
            Units::CmuUnits,
            Units::Unknown,
        ]
        .into_iter()
        .find(|u| u.short_name().eq_ignore_ascii_case(s))
    }
}

/// The world axis that points up.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum UpAxis {
    X,
    Y,
    Z,
}

impl UpAxis {
    pub fn index(self) -> usize {
        match self {
            UpAxis::X => 0,
            UpAxis::Y => 1,
            UpAxis::Z => 2,
        }
    }

    pub fn from_index(i: usize) -> UpAxis {
        match i {
            0 => UpAxis::X,
            2 => UpAxis::Z,
            _ => UpAxis::Y,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            UpAxis::X => "x",
            UpAxis::Y => "y",
            UpAxis::Z => "z",
        }
    }

    pub fn from_name(s: &str) -> Option<UpAxis> {
        match s.to_ascii_lowercase().as_str() {
            "x" => Some(UpAxis::X),
            "y" => Some(UpAxis::Y),
            "z" => Some(UpAxis::Z),
            _ => None,
        }
    }

    /// The unit vector of this axis.
    pub fn vector(self) -> DVec3 {
        let mut v = DVec3::ZERO;
        v[self.index()] = 1.0;
        v
    }

    /// The indices of the two world axes that span the ground, in the order walk paths give
    /// their coordinates: X, Z for Y up; X, Y for Z up; Y, Z for X up.
    pub fn ground_indices(self) -> [usize; 2] {
        match self {
            UpAxis::Y => [0, 2],
            UpAxis::Z => [0, 1],
            UpAxis::X => [1, 2],
        }
    }

    /// The two unit vectors that span the ground ([`UpAxis::ground_indices`]).
    pub fn ground_axes(self) -> [DVec3; 2] {
        self.ground_indices()
            .map(|i| UpAxis::from_index(i).vector())
    }

    /// `v` projected onto the ground plane through the origin: `v − up (v · up)`.
    pub fn on_ground(self, v: DVec3) -> DVec3 {
        let up = self.vector();
        v - up * v.dot(up)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ground_axes_span_the_plane_the_projection_lands_on() {
        let v = DVec3::new(1.5, -2.0, 0.25);
        for up in [UpAxis::X, UpAxis::Y, UpAxis::Z] {
            let [a, b] = up.ground_axes();
            assert_eq!(a.dot(b), 0.0);
            assert_eq!((a.length(), b.length()), (1.0, 1.0));
            assert_eq!((a.dot(up.vector()), b.dot(up.vector())), (0.0, 0.0));
            let g = up.on_ground(v);
            assert_eq!(g.dot(up.vector()), 0.0);
            // What is left is v's ground part: v = its ground coordinates + its height.
            assert_eq!(g, a * v.dot(a) + b * v.dot(b));
            assert_eq!(g + up.vector() * v.dot(up.vector()), v);
        }
        assert_eq!(UpAxis::Y.ground_axes(), [DVec3::X, DVec3::Z]);
    }
}
