//! Annotated frame ranges: a CSV `file,primitive,start,end`, or the authors' text format (a
//! `.bvh` line followed by `action primitive start end` lines).

use std::path::{Path, PathBuf};

use super::DatabaseError;

/// One annotated range: frames `start..end` (end exclusive) of `file`.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    pub file: PathBuf,
    pub label: String,
    pub start: usize,
    pub end: usize,
    /// 1-based line in the annotation file.
    pub line: usize,
}

fn bad(path: &Path, line: usize, message: String) -> DatabaseError {
    DatabaseError::Segments {
        path: path.to_path_buf(),
        line,
        message,
    }
}

fn frame(path: &Path, line: usize, text: &str, what: &str) -> Result<usize, DatabaseError> {
    text.trim().parse::<usize>().map_err(|_| {
        bad(
            path,
            line,
            format!("{what} `{}` is not a frame number", text.trim()),
        )
    })
}

/// Parses `start` and `end` frames and checks that the range is not empty.
fn range(
    path: &Path,
    line: usize,
    start: &str,
    end: &str,
) -> Result<(usize, usize), DatabaseError> {
    let start = frame(path, line, start, "start")?;
    let end = frame(path, line, end, "end")?;
    if end <= start {
        return Err(bad(
            path,
            line,
            format!("end {end} is not after start {start}"),
        ));
    }
    Ok((start, end))
}

/// Reads a CSV with header `file,primitive,start,end`; file paths are relative to the CSV.
pub fn read_segments_csv(path: &Path) -> Result<Vec<Segment>, DatabaseError> {
    let text = std::fs::read_to_string(path).map_err(|source| DatabaseError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let base = path.parent().unwrap_or(Path::new("."));
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let row = raw.trim();
        if row.is_empty() || row.starts_with('#') {
            continue;
        }
        let cols: Vec<&str> = row.split(',').map(str::trim).collect();
        if line == 1 && cols.first() == Some(&"file") {
            continue;
        }
        if cols.len() != 4 {
            return Err(bad(
                path,
                line,
                format!(
                    "expected 4 columns file,primitive,start,end, found {}",
                    cols.len()
                ),
            ));
        }
        let (start, end) = range(path, line, cols[2], cols[3])?;
        out.push(Segment {
            file: base.join(cols[0]),
            label: cols[1].to_string(),
            start,
            end,
            line,
        });
    }
    Ok(out)
}

/// Reads the authors' annotation format. The label of a range is `action_primitive`
/// (e.g. `walk_leftStance`); `.bvh` paths are relative to the annotation file.
pub fn read_annotations(path: &Path) -> Result<Vec<Segment>, DatabaseError> {
    let text = std::fs::read_to_string(path).map_err(|source| DatabaseError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let base = path.parent().unwrap_or(Path::new("."));
    let mut out = Vec::new();
    let mut current: Option<PathBuf> = None;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let row = raw.trim();
        if row.is_empty() || row.starts_with('#') {
            continue;
        }
        if row.to_ascii_lowercase().ends_with(".bvh") {
            current = Some(base.join(row));
            continue;
        }
        let cols: Vec<&str> = row.split_whitespace().collect();
        let Some(file) = &current else {
            return Err(bad(path, line, "a range before any `.bvh` line".into()));
        };
        if cols.len() != 4 {
            return Err(bad(
                path,
                line,
                format!(
                    "expected `action primitive start end`, found {} fields",
                    cols.len()
                ),
            ));
        }
        let (start, end) = range(path, line, cols[2], cols[3])?;
        out.push(Segment {
            file: file.clone(),
            label: format!("{}_{}", cols[0], cols[1]),
            start,
            end,
            line,
        });
    }
    Ok(out)
}
