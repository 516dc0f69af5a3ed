//! What the workbench offers to pick from: the ships and scripts compiled into the binary, the
//! files in `ships/` and `scripts/` of the working directory, the measured files beside them,
//! and the user's own files.

use crate::cli::STANDARD_SHIPS;
use crate::script::standard_scripts;
use std::path::{Path, PathBuf};

/// Where a ship or a script comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// Compiled into the binary: file name and text.
    Embedded { name: &'static str, text: &'static str },
    /// A file, read when a run starts (so an edited file is re-read).
    File(PathBuf),
}

impl Source {
    /// The name used in messages and for the record: the embedded file name or the path.
    pub fn name(&self) -> String {
        match self {
            Source::Embedded { name, .. } => name.to_string(),
            Source::File(p) => p.display().to_string(),
        }
    }

    pub fn path(&self) -> Option<&Path> {
        match self {
            Source::File(p) => Some(p),
            Source::Embedded { .. } => None,
        }
    }

    /// The name without directory and extension, for file names of saved runs.
    pub fn stem(&self) -> String {
        let n = self.name();
        Path::new(&n).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or(n)
    }
}

/// One entry of a pick list.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Entry {
    pub source: Source,
}

impl Entry {
    pub fn embedded(name: &'static str, text: &'static str) -> Entry {
        Entry { source: Source::Embedded { name, text } }
    }

    pub fn file(path: impl Into<PathBuf>) -> Entry {
        Entry { source: Source::File(path.into()) }
    }

    /// The list label: the file name, with `built-in` for an embedded one.
    pub fn label(&self) -> String {
        match &self.source {
            Source::Embedded { name, .. } => format!("{name}  (built-in)"),
            Source::File(p) => p.display().to_string(),
        }
    }
}

/// The ships and the scripts on offer, built-in ones first, and the measured files to replay.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Catalog {
    pub ships: Vec<Entry>,
    pub scripts: Vec<Entry>,
    pub measured: Vec<PathBuf>,
}

impl Catalog {
    /// Only what is compiled into the binary (what tests use: no file system).
    pub fn embedded() -> Catalog {
        Catalog {
            ships: STANDARD_SHIPS.iter().map(|(n, t)| Entry::embedded(n, t)).collect(),
            scripts: standard_scripts().iter().map(|(n, t)| Entry::embedded(n, t)).collect(),
            measured: Vec::new(),
        }
    }

    /// The built-in entries, then `DIR/ships/*.toml`, and `DIR/scripts/*.rhai` and `DIR/*.rhai`
    /// (the user's own scripts, and copies of built-in ones made to edit them), sorted by name;
    /// the measured files are `DIR/*.csv`, `DIR/*.dat` and the same in `DIR/data/`.
    pub fn discover(dir: &Path) -> Catalog {
        let mut c = Catalog::embedded();
        // `ships/x.toml` rather than `./ships/x.toml` in the lists.
        let tidy = |p: PathBuf| {
            if dir == Path::new(".") { p.strip_prefix(".").map(Path::to_path_buf).unwrap_or(p) } else { p }
        };
        c.ships.extend(files(&dir.join("ships"), "toml").into_iter().map(tidy).map(Entry::file));
        c.scripts.extend(files(&dir.join("scripts"), "rhai").into_iter().map(tidy).map(Entry::file));
        c.scripts.extend(files(dir, "rhai").into_iter().map(tidy).map(Entry::file));
        for d in [dir.to_path_buf(), dir.join("data")] {
            for ext in ["csv", "dat"] {
                c.measured.extend(files(&d, ext).into_iter().map(tidy));
            }
        }
        c
    }

    /// Index of the measured file named on the command line, added to the list if it is not in
    /// it; `None` if there is no such file.
    pub fn find_or_add_measured(&mut self, arg: &Path) -> Option<usize> {
        if !arg.is_file() {
            return None;
        }
        if let Some(i) = self.measured.iter().position(|p| same_file(p, arg)) {
            return Some(i);
        }
        self.measured.push(arg.to_path_buf());
        Some(self.measured.len() - 1)
    }

    /// Index of the ship named on the command line: a file (added to the list if it is not in
    /// it), else a built-in ship of that file name. `None` if it is neither.
    pub fn find_or_add_ship(&mut self, arg: &Path) -> Option<usize> {
        find_or_add(&mut self.ships, arg)
    }

    /// The same for a script.
    pub fn find_or_add_script(&mut self, arg: &Path) -> Option<usize> {
        find_or_add(&mut self.scripts, arg)
    }

    /// Index of a built-in ship by file name.
    pub fn embedded_ship(&self, name: &str) -> Option<usize> {
        self.ships.iter().position(|e| matches!(&e.source, Source::Embedded { name: n, .. } if *n == name))
    }

    pub fn embedded_script(&self, name: &str) -> Option<usize> {
        self.scripts.iter().position(|e| matches!(&e.source, Source::Embedded { name: n, .. } if *n == name))
    }
}

fn find_or_add(list: &mut Vec<Entry>, arg: &Path) -> Option<usize> {
    if arg.is_file() {
        if let Some(i) = list.iter().position(|e| e.source.path().is_some_and(|p| same_file(p, arg))) {
            return Some(i);
        }
        list.push(Entry::file(arg));
        return Some(list.len() - 1);
    }
    let name = arg.file_name()?.to_string_lossy().into_owned();
    let with_ext = |ext: &str| if name.contains('.') { name.clone() } else { format!("{name}.{ext}") };
    list.iter().position(|e| match &e.source {
        Source::Embedded { name: n, .. } => *n == name || *n == with_ext("toml") || *n == with_ext("rhai"),
        Source::File(_) => false,
    })
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// The files `DIR/*.EXT`, sorted; none if the directory does not exist.
fn files(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let Ok(rd) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut out: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.extension().is_some_and(|x| x == ext))
        .collect();
    out.sort();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discovers_files_beside_the_built_in_ones() {
        let dir = std::env::temp_dir().join(format!("helmsman-catalog-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("ships")).unwrap();
        std::fs::write(dir.join("ships/mine.toml"), "").unwrap();
        std::fs::write(dir.join("mine.rhai"), "").unwrap();
        std::fs::write(dir.join("notes.txt"), "").unwrap();
        std::fs::create_dir_all(dir.join("data")).unwrap();
        std::fs::write(dir.join("data/trial.csv"), "").unwrap();
        std::fs::write(dir.join("model_test.dat"), "").unwrap();
        let mut c = Catalog::discover(&dir);
        let e = Catalog::embedded();
        assert_eq!(c.ships.len(), e.ships.len() + 1);
        assert_eq!(c.scripts.len(), e.scripts.len() + 1);
        assert!(c.scripts.last().unwrap().label().ends_with("mine.rhai"));
        assert_eq!(c.measured, vec![dir.join("model_test.dat"), dir.join("data/trial.csv")]);
        assert_eq!(c.find_or_add_measured(&dir.join("data/trial.csv")), Some(1), "already listed");
        assert_eq!(c.find_or_add_measured(&dir.join("notes.txt")), Some(2));
        assert_eq!(c.find_or_add_measured(&dir.join("no such file.csv")), None);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn built_in_names_are_found_with_or_without_extension() {
        let mut c = Catalog::embedded();
        assert_eq!(c.find_or_add_script(Path::new("zigzag")), c.embedded_script("zigzag.rhai"));
        assert_eq!(c.find_or_add_ship(Path::new("no/such/faust.toml")), c.embedded_ship("faust.toml"));
        assert_eq!(c.find_or_add_ship(Path::new("nonsense.toml")), None);
    }
}
