//! Length units and up axis: guessed from the poses, overridable by the user.

use glam::DVec3;

use super::skeleton::Take;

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

/// Guesses the up axis and the standing height from up to 16 evenly spaced frames.
///
/// Up axis: the dominant axis of the vector from the feet (joints named foot/ankle/toe) to the
/// head (a joint named head); without such names, the axis with the largest mean extent of the
/// joint cloud. Height: the largest extent along the up axis over the sampled frames.
pub fn detect_up_axis_and_height(take: &Take) -> (UpAxis, f64) {
    let frames = take.num_frames();
    if frames == 0 || take.skeleton.joints.is_empty() {
        return (UpAxis::Y, 0.0);
    }
    let lower: Vec<String> = take
        .skeleton
        .joints
        .iter()
        .map(|j| j.name.to_ascii_lowercase())
        .collect();
    let head = lower.iter().position(|n| n.contains("head"));
    let feet: Vec<usize> = lower
        .iter()
        .enumerate()
        .filter(|(_, n)| n.contains("foot") || n.contains("ankle") || n.contains("toe"))
        .map(|(i, _)| i)
        .collect();
    let samples = frames.min(16);
    let mut pose = super::Pose::new(&take.skeleton);
    let mut head_minus_feet = DVec3::ZERO;
    let mut mean_extent = DVec3::ZERO;
    let mut extents = Vec::with_capacity(samples);
    for s in 0..samples {
        let f = s * (frames - 1) / samples.max(2).saturating_sub(1).max(1);
        let f = f.min(frames - 1);
        pose.compute(take, f);
        let mut cloud = pose.positions.clone();
        cloud.extend(pose.end_site_positions(&take.skeleton));
        let lo = cloud
            .iter()
            .fold(DVec3::splat(f64::INFINITY), |a, b| a.min(*b));
        let hi = cloud
            .iter()
            .fold(DVec3::splat(f64::NEG_INFINITY), |a, b| a.max(*b));
        extents.push(hi - lo);
        mean_extent += hi - lo;
        if let (Some(h), false) = (head, feet.is_empty()) {
            let foot_mean =
                feet.iter().map(|&i| pose.positions[i]).sum::<DVec3>() / feet.len() as f64;
            head_minus_feet += pose.positions[h] - foot_mean;
        }
    }
    let axis_of = |v: DVec3| {
        let a = v.abs();
        if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        }
    };
    let up = if head_minus_feet.length() > 0.0 {
        axis_of(head_minus_feet)
    } else if mean_extent.max_element() > 0.0 {
        axis_of(mean_extent)
    } else {
        1 // a single point (a rigid object's root): keep the BVH convention, Y up
    };
    let height = extents.iter().map(|e| e[up]).fold(0.0, f64::max);
    (UpAxis::from_index(up), height)
}

impl Take {
    /// Rescales every length of the take (bones, End Sites, root and varying translations,
    /// height) from its units to `to`. Both units must be known: files in unknown units are
    /// never mixed with others unconverted.
    ///
    /// ```
    /// use motion_atlas::{bvh::Bvh, motion::{Take, Units}};
    /// let text = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0.9 0\n";
    /// let mut take = Take::from_bvh(&Bvh::parse(text.as_bytes()).unwrap()).unwrap();
    /// take.skeleton.units = Units::Metres;
    /// take.convert_units(Units::Centimetres).unwrap();
    /// assert!((take.root_translation[0].y - 90.0).abs() < 1e-9);
    /// ```
    pub fn convert_units(&mut self, to: Units) -> Result<(), String> {
        let from = self.skeleton.units;
        if from == to {
            return Ok(());
        }
        let (Some(a), Some(b)) = (from.cm_per_unit(), to.cm_per_unit()) else {
            return Err(format!(
                "cannot convert from {} to {}: the units are unknown (set `units` in a database description)",
                from.short_name(),
                to.short_name()
            ));
        };
        let s = a / b;
        let sk = &mut self.skeleton;
        sk.joints.iter_mut().for_each(|j| j.bone *= s);
        sk.end_sites.iter_mut().for_each(|e| e.offset *= s);
        sk.height *= s;
        sk.units = to;
        self.root_translation.iter_mut().for_each(|t| *t *= s);
        for v in &mut self.varying {
            v.values.iter_mut().for_each(|t| *t *= s);
        }
        Ok(())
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
