//! Helpers shared by the test modules: the project's root, a temporary folder to write files
//! into, and the real executable run inside it.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository's root (where `problems/` lies).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Text of a process's output.
pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Run the real `magswarm args...` in `dir`.
pub fn magswarm(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_magswarm"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("runs magswarm")
}

/// A temporary folder, removed when dropped.
pub struct Dir {
    dir: tempfile::TempDir,
}

impl Dir {
    pub fn new() -> Dir {
        Dir {
            dir: tempfile::tempdir().expect("a temporary folder"),
        }
    }

    pub fn path(&self) -> &Path {
        self.dir.path()
    }

    /// Write `contents` to `name` (folders made as needed); its path.
    pub fn write(&self, name: &str, contents: &str) -> PathBuf {
        let path = self.path().join(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).expect("folders");
        }
        std::fs::write(&path, contents).expect("writes");
        path
    }

    /// A library problem's text.
    pub fn library(name: &str) -> String {
        std::fs::read_to_string(root().join("problems").join(name)).expect("a library problem")
    }

    /// Run `magswarm args...` in this folder.
    pub fn run(&self, args: &[&str]) -> Output {
        magswarm(args, self.path())
    }

    /// Every file below this folder, relative to it, sorted.
    pub fn files(&self) -> Vec<PathBuf> {
        fn walk(base: &Path, dir: &Path, out: &mut Vec<PathBuf>) {
            for e in std::fs::read_dir(dir).expect("lists").flatten() {
                let p = e.path();
                if p.is_dir() {
                    walk(base, &p, out);
                } else {
                    out.push(p.strip_prefix(base).expect("below").to_path_buf());
                }
            }
        }
        let mut out = Vec::new();
        walk(self.path(), self.path(), &mut out);
        out.sort();
        out
    }
}

/// Header and records of a CSV file.
pub fn read_csv(path: &Path) -> (csv::StringRecord, Vec<csv::StringRecord>) {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let header = r.headers().expect("a header").clone();
    let rows = r.records().map(|x| x.expect("a record")).collect();
    (header, rows)
}

/// The column `name` of `header`.
pub fn col(header: &csv::StringRecord, name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}
