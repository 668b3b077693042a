//! The one output stage of every command: the files a run reads and the files it will write,
//! checked against each other before anything is written, then staged and committed together.
//!
//! An [`OutputPlan`] is told the inputs as soon as they are parsed ([`OutputPlan::input`]) and
//! the outputs as soon as their names are known ([`OutputPlan::output`]). An output is refused,
//! with [`Error::Usage`] naming it, when it would land (after symlinks, `..` and hard links)
//! on an input, on another planned output, on a directory, or on a file that is not a regular
//! one: a FIFO, a socket or a block device (or a symbolic link to one). A character device
//! (such as `/dev/null`) is written through at the commit, never replaced. Planned files are staged
//! ([`OutputPlan::stage`]) and renamed into place only by [`OutputPlan::commit`], all together
//! (see [`Batch`]); a plan dropped without a commit leaves nothing, not even the directories it
//! created.

use std::path::{Component, Path, PathBuf};
use std::sync::Mutex;

use super::staging::{special, Batch, Special};
use crate::error::{Error, Result};

/// Where a path lands: its absolute form with symlinks and `..` resolved as far as it exists,
/// and, for an existing file, its device and inode (which a hard link shares).
#[derive(Clone, Debug, PartialEq, Eq)]
struct Place {
    resolved: PathBuf,
    /// The path itself, absolute and without `.`/`..`, but with its last component unresolved
    /// (a rename replaces a symlink there, not its target).
    lexical: PathBuf,
    inode: Option<(u64, u64)>,
}

impl Place {
    fn of(path: &Path) -> Place {
        let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
        let lexical = normalize(&absolute);
        Place {
            resolved: resolve(&absolute),
            inode: inode(path),
            lexical,
        }
    }

    fn same_file(&self, other: &Place) -> bool {
        self.resolved == other.resolved
            || self.lexical == other.lexical
            || self.lexical == other.resolved
            || self.resolved == other.lexical
            || matches!((self.inode, other.inode), (Some(a), Some(b)) if a == b)
    }
}

/// Where `path` lands: absolute, with symlinks and `..` resolved as far as it exists and the
/// rest applied lexically, so that two spellings of one file (existing or not) compare equal.
pub fn resolve_path(path: &Path) -> PathBuf {
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    resolve(&absolute)
}

/// `path` with `.` removed and `..` applied lexically.
fn normalize(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            c => out.push(c.as_os_str()),
        }
    }
    out
}

/// The canonical form of the longest existing prefix of `path` (absolute), with the rest
/// appended lexically.
fn resolve(path: &Path) -> PathBuf {
    if let Ok(c) = path.canonicalize() {
        return c;
    }
    let mut rest = Vec::new();
    let mut p = path.to_path_buf();
    loop {
        match p.file_name() {
            Some(name) => rest.push(name.to_os_string()),
            None => {
                // `..` or the root: resolve what is left lexically.
                return normalize(path);
            }
        }
        if !p.pop() {
            return normalize(path);
        }
        if let Ok(c) = p.canonicalize() {
            let mut out = c;
            for name in rest.iter().rev() {
                out.push(name);
            }
            return normalize(&out);
        }
    }
}

#[cfg(unix)]
fn inode(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn inode(_: &Path) -> Option<(u64, u64)> {
    None
}

#[derive(Default)]
struct State {
    inputs: Vec<(PathBuf, Place)>,
    outputs: Vec<(PathBuf, Place)>,
}

/// The inputs and outputs of one run (see the module docs). `Sync`: stage from threads.
pub struct OutputPlan {
    state: Mutex<State>,
    batch: Batch,
    /// What a refusal tells the user to do, e.g. "choose another --out".
    hint: String,
}

impl Default for OutputPlan {
    fn default() -> Self {
        OutputPlan::new()
    }
}

impl OutputPlan {
    pub fn new() -> OutputPlan {
        OutputPlan {
            state: Mutex::default(),
            batch: Batch::new(),
            hint: "choose another output".into(),
        }
    }

    /// Sets what a refusal tells the user to do (default "choose another output"), such as
    /// "choose another --out".
    pub fn with_hint(mut self, hint: impl Into<String>) -> OutputPlan {
        self.hint = hint.into();
        self
    }

    fn state(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Records a file the run reads: no output may land on it.
    pub fn input(&self, path: impl AsRef<Path>) {
        let path = path.as_ref();
        let place = Place::of(path);
        self.state().inputs.push((path.to_path_buf(), place));
    }

    /// [`OutputPlan::input`] for each path.
    pub fn inputs<P: AsRef<Path>>(&self, paths: impl IntoIterator<Item = P>) {
        for p in paths {
            self.input(p);
        }
    }

    /// Records a file the run will write; refuses one that would land on an input, on another
    /// planned output, on a directory or on a FIFO, socket or block device (or a link to one;
    /// nothing is written either way). A character device is written through at the commit.
    /// Planning the same spelling twice is allowed (it is one file).
    pub fn output(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let place = Place::of(path);
        let mut s = self.state();
        let hint = &self.hint;
        if let Some((input, _)) = s.inputs.iter().find(|(_, p)| p.same_file(&place)) {
            let which = if input == path {
                "an input".to_string()
            } else {
                format!("an input ({})", input.display())
            };
            return Err(Error::Usage(format!(
                "{}: output would overwrite {which}; {hint}",
                path.display()
            )));
        }
        if std::fs::metadata(path).is_ok_and(|m| m.is_dir()) {
            return Err(Error::Usage(format!(
                "{}: output is a directory, not a file; {hint}",
                path.display()
            )));
        }
        if let Some(Special::Refused(what)) = special(path) {
            return Err(Error::Usage(format!(
                "{}: output is {what}; pamip replaces only regular files (and writes through \
                 character devices such as /dev/null); {hint}",
                path.display()
            )));
        }
        match s.outputs.iter().find(|(_, p)| p.same_file(&place)) {
            Some((other, _)) if other == path => Ok(()),
            Some((other, _)) => Err(Error::Usage(format!(
                "{}: two outputs would be the same file (also {}); {hint}",
                path.display(),
                other.display()
            ))),
            None => {
                s.outputs.push((path.to_path_buf(), place));
                Ok(())
            }
        }
    }

    /// Whether `path` (as spelled) is planned.
    pub fn is_planned(&self, path: &Path) -> bool {
        self.state().outputs.iter().any(|(p, _)| p == path)
    }

    /// The planned outputs, in the order planned.
    pub fn outputs(&self) -> Vec<PathBuf> {
        self.state()
            .outputs
            .iter()
            .map(|(p, _)| p.clone())
            .collect()
    }

    /// Stages `bytes` for `path`, planning it first if it is not yet (with the same checks).
    /// Nothing is replaced until [`OutputPlan::commit`].
    pub fn stage(&self, path: &Path, bytes: &[u8]) -> Result<()> {
        if !self.is_planned(path) {
            self.output(path)?;
        }
        self.batch.stage(path, bytes)
    }

    /// Renames every staged file into place, together (see [`Batch::commit`]).
    pub fn commit(self) -> Result<()> {
        self.batch.commit()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_that_land_on_inputs_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::write(d.join("tex.png"), b"x").unwrap();
        std::fs::create_dir(d.join("s")).unwrap();
        let plan = OutputPlan::new();
        plan.input(d.join("tex.png"));
        for bad in [
            d.join("tex.png"),
            d.join("s/../tex.png"),
            d.join("./tex.png"),
        ] {
            let e = plan.output(&bad).unwrap_err().to_string();
            assert!(e.contains("output would overwrite"), "{e}");
        }
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(d.join("tex.png"), d.join("link.png")).unwrap();
            assert!(plan.output(d.join("link.png")).is_err());
            std::fs::hard_link(d.join("tex.png"), d.join("hard.png")).unwrap();
            assert!(plan.output(d.join("hard.png")).is_err());
        }
        assert!(plan
            .output(d.join("s"))
            .unwrap_err()
            .to_string()
            .contains("directory"));
        plan.output(d.join("out/a.png")).unwrap();
        plan.output(d.join("out/a.png")).unwrap();
        let e = plan
            .output(d.join("out/../out/a.png"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("two outputs"), "{e}");
        assert_eq!(std::fs::read(d.join("tex.png")).unwrap(), b"x");
        assert!(!d.join("out").exists());
    }

    #[test]
    fn a_plan_dropped_without_commit_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        {
            let plan = OutputPlan::new();
            plan.stage(&d.join("new/deep/a.bin"), b"1").unwrap();
            assert!(d.join("new/deep").is_dir());
        }
        assert!(!d.join("new").exists(), "left the directories it made");
        let plan = OutputPlan::new();
        plan.stage(&d.join("new/a.bin"), b"1").unwrap();
        plan.stage(&d.join("new/b.bin"), b"2").unwrap();
        plan.commit().unwrap();
        assert_eq!(std::fs::read(d.join("new/b.bin")).unwrap(), b"2");
    }
}
