//! The BVH writer. Numbers are written in Rust's shortest round-trip form, so reading a written
//! file gives back exactly the same `f64` values.

use std::io::{self, Write};

use super::{Bvh, NodeKind};

/// Writes `bvh` as BVH text (tab indentation, LF line ends).
pub fn write_bvh(bvh: &Bvh, out: &mut impl Write) -> io::Result<()> {
    let mut w = io::BufWriter::new(out);
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); bvh.nodes.len()];
    for (i, node) in bvh.nodes.iter().enumerate() {
        if let Some(p) = node.parent {
            children[p].push(i);
        }
    }
    writeln!(w, "HIERARCHY")?;
    // Iterative depth-first walk: (node, depth, opened?)
    let mut stack: Vec<(usize, usize, bool)> = bvh
        .nodes
        .iter()
        .enumerate()
        .filter(|(_, n)| n.parent.is_none())
        .map(|(i, _)| (i, 0, false))
        .rev()
        .collect();
    while let Some((i, depth, opened)) = stack.pop() {
        let node = &bvh.nodes[i];
        let indent = "\t".repeat(depth);
        if opened {
            writeln!(w, "{indent}}}")?;
            continue;
        }
        match node.kind {
            NodeKind::Root => writeln!(w, "{indent}ROOT {}", node.name)?,
            NodeKind::Joint => writeln!(w, "{indent}JOINT {}", node.name)?,
            NodeKind::EndSite => writeln!(w, "{indent}End Site")?,
        }
        writeln!(w, "{indent}{{")?;
        let [x, y, z] = node.offset;
        writeln!(w, "{indent}\tOFFSET {x:?} {y:?} {z:?}")?;
        if node.kind != NodeKind::EndSite {
            write!(w, "{indent}\tCHANNELS {}", node.channels.len())?;
            for ch in &node.channels {
                write!(w, " {}", ch.name())?;
            }
            writeln!(w)?;
        }
        stack.push((i, depth, true));
        for &child in children[i].iter().rev() {
            stack.push((child, depth + 1, false));
        }
    }
    writeln!(w, "MOTION")?;
    writeln!(w, "Frames: {}", bvh.frames)?;
    writeln!(w, "Frame Time: {:?}", bvh.frame_time)?;
    if bvh.num_channels > 0 {
        for frame in bvh.values.chunks_exact(bvh.num_channels) {
            let mut first = true;
            for v in frame {
                if !first {
                    w.write_all(b" ")?;
                }
                first = false;
                write!(w, "{v:?}")?;
            }
            writeln!(w)?;
        }
    }
    w.flush()
}
