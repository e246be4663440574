//! Export of a prepared primitive as a numpy `.npz` (for external implementations such as
//! `shared/peer/peer.py`): `frames` (N, T, D), `parents` (J,), `offsets` (J, 3),
//! `joint_names` (J,), `warps` (N, T), `clip_names` (N,).

use std::io::{self, Cursor};
use std::path::Path;

use npyz::WriterBuilder;

use super::build::Primitive;

fn unicode_dtype(strings: &[&str]) -> npyz::DType {
    let width = strings
        .iter()
        .map(|s| s.chars().count())
        .max()
        .unwrap_or(1)
        .max(1);
    let type_str: npyz::TypeStr = format!("<U{width}").parse().expect("a valid type string");
    npyz::DType::Plain(type_str)
}

/// Encodes the primitive as npz bytes.
pub fn npz_bytes(p: &Primitive) -> io::Result<Vec<u8>> {
    let mut buffer = Cursor::new(Vec::new());
    {
        let mut npz = npyz::npz::NpzWriter::new(&mut buffer);
        let (n, t, d, j) = (p.num_clips(), p.frames, p.dims, p.skeleton.num_joints());
        let mut w = npz
            .array::<f64>("frames", Default::default())?
            .default_dtype()
            .shape(&[n as u64, t as u64, d as u64])
            .begin_nd()?;
        w.extend(p.features.iter().copied())?;
        w.finish()?;

        let mut w = npz
            .array::<i64>("parents", Default::default())?
            .default_dtype()
            .shape(&[j as u64])
            .begin_nd()?;
        w.extend(p.skeleton.parents_i64())?;
        w.finish()?;

        let mut w = npz
            .array::<f64>("offsets", Default::default())?
            .default_dtype()
            .shape(&[j as u64, 3])
            .begin_nd()?;
        w.extend(p.skeleton.joints.iter().flat_map(|jt| jt.bone.to_array()))?;
        w.finish()?;

        let mut w = npz
            .array::<f64>("warps", Default::default())?
            .default_dtype()
            .shape(&[n as u64, t as u64])
            .begin_nd()?;
        w.extend(
            p.clips
                .iter()
                .flat_map(|c| c.warp.iter().map(move |x| x + c.start as f64)),
        )?;
        w.finish()?;

        for (name, strings) in [
            (
                "joint_names",
                p.skeleton
                    .joints
                    .iter()
                    .map(|jt| jt.name.as_str())
                    .collect::<Vec<_>>(),
            ),
            (
                "clip_names",
                p.clips.iter().map(|c| c.name.as_str()).collect::<Vec<_>>(),
            ),
        ] {
            let mut w = npz
                .array::<str>(name, Default::default())?
                .dtype(unicode_dtype(&strings))
                .shape(&[strings.len() as u64])
                .begin_nd()?;
            for s in &strings {
                w.push(*s)?;
            }
            w.finish()?;
        }
        npz.zip_writer().finish()?;
    }
    Ok(buffer.into_inner())
}

/// Writes the primitive to `path` atomically.
pub fn write_npz(p: &Primitive, path: &Path) -> io::Result<()> {
    crate::fsio::write_atomic(path, &npz_bytes(p)?)
}
