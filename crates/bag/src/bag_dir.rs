//! rosbag2's bag layout: a directory `<name>/` holding `metadata.yaml` and
//! `<name>_0.mcap`, `<name>_1.mcap`, ... (one per split). The tools take such a
//! directory or a single `.mcap` file, as `ros2 bag` does.

use std::io::ErrorKind;
use std::path::{Path, PathBuf};

/// The `n`-th file of the bag directory `dir`: `<dir name>_<n>.mcap`, as rosbag2 names it.
pub fn split_file(dir: &Path, n: u64) -> PathBuf {
    let name = dir.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "bag".into());
    dir.join(format!("{name}_{n}.mcap"))
}

/// Creates the bag directory `dir` (and missing parents). An existing `dir` is an
/// error (`AlreadyExists`): a recording never writes into an old one.
pub fn create(dir: &Path) -> std::io::Result<()> {
    if let Some(parent) = dir.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)?;
    }
    std::fs::create_dir(dir)
}

/// Creates `base`, or `base-2`, `base-3`, ... if taken, and returns the one created.
/// The name is claimed by `create_dir` itself, so two nodes started in the same second
/// cannot both get it (checking `exists()` first would leave that window open).
pub fn create_unused(base: &Path) -> std::io::Result<PathBuf> {
    let name = base.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "bag".into());
    let mut last = None;
    for n in 1u32..10_000 {
        let p = if n == 1 { base.to_path_buf() } else { base.with_file_name(format!("{name}-{n}")) };
        match create(&p) {
            Ok(()) => return Ok(p),
            Err(e) if e.kind() == ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last.unwrap_or_else(|| std::io::Error::new(ErrorKind::AlreadyExists, "every name is taken")))
}

/// The split index of a file named `<anything>_<n>.mcap` (rosbag2's naming).
fn split_index(p: &Path) -> Option<u64> {
    let stem = p.file_stem()?.to_str()?;
    stem.rsplit_once('_')?.1.parse().ok()
}

/// A bag to read: the MCAP files in playing order.
#[derive(Debug, Clone, PartialEq)]
pub struct BagFiles {
    /// The path as given (a directory or a file).
    pub path: PathBuf,
    /// `path` is a bag directory (not a single `.mcap` file).
    pub is_dir: bool,
    /// The MCAP files, in split order (`path` itself for a single file).
    pub files: Vec<PathBuf>,
}

/// The files of `path`: the `.mcap` files of a bag directory in split order, or the file
/// itself. The directory is listed rather than trusting `metadata.yaml`, which a node
/// killed during a split leaves stale (the listing finds the file it does not name).
pub fn files(path: &Path) -> Result<BagFiles, super::bag::BagError> {
    let io = |e| super::bag::BagError::Io { path: path.into(), source: e };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_dir() {
        return Ok(BagFiles { path: path.into(), is_dir: false, files: vec![path.into()] });
    }
    let mut files = vec![];
    for e in std::fs::read_dir(path).map_err(io)? {
        let p = e.map_err(io)?.path();
        if p.extension().is_some_and(|x| x == "mcap") && p.is_file() {
            files.push(p);
        }
    }
    files.sort_by(|a, b| (split_index(a), a).cmp(&(split_index(b), b)));
    if files.is_empty() {
        return Err(super::bag::BagError::Io {
            path: path.into(),
            source: std::io::Error::new(ErrorKind::NotFound, "a directory without .mcap files (not a bag)"),
        });
    }
    Ok(BagFiles { path: path.into(), is_dir: true, files })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("hypoid_bagdir_{name}_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn a_taken_name_gets_the_next_suffix() {
        let base = scratch("taken").join("run");
        assert_eq!(create_unused(&base).expect("first"), base);
        let second = create_unused(&base).expect("second");
        assert_eq!(second.file_name().and_then(|s| s.to_str()), Some("run-2"));
        assert_eq!(create_unused(&base).expect("third").file_name().and_then(|s| s.to_str()), Some("run-3"));
        assert_eq!(create(&base).map_err(|e| e.kind()), Err(ErrorKind::AlreadyExists));
        let _ = std::fs::remove_dir_all(base.parent().expect("parent"));
    }

    #[test]
    fn files_come_in_split_order() {
        let d = scratch("order").join("b");
        create(&d).expect("dir");
        for n in [10, 2, 0, 1] {
            std::fs::write(split_file(&d, n), b"").expect("file");
        }
        std::fs::write(d.join("metadata.yaml"), b"").expect("yaml");
        let names: Vec<String> = files(&d)
            .expect("files")
            .files
            .iter()
            .filter_map(|p| p.file_name().map(|s| s.to_string_lossy().into_owned()))
            .collect();
        assert_eq!(names, ["b_0.mcap", "b_1.mcap", "b_2.mcap", "b_10.mcap"]);
        let _ = std::fs::remove_dir_all(d.parent().expect("parent"));
    }
}
