//! Temporary files and all-or-nothing commits, and what an interrupt does with them.
//!
//! Every temporary file pamip creates is registered here before it exists and forgotten once
//! it has been renamed or removed. [`exit_interrupted`] (the CLI calls it on Ctrl-C, SIGTERM or
//! SIGHUP) removes every registered temporary file, and every output directory a run created
//! that is still empty, and exits; no new temporary file can appear after it has started.
//!
//! A [`Batch`] stages many files (each written whole to a temporary file in its final
//! directory and flushed to disk) and commits them together: the renames run while the
//! registry is locked, so an interrupt either comes before the commit (nothing is replaced)
//! or waits for its end (everything is). Dropping a batch without committing removes its files.
//!
//! **Special files.** Only regular files are ever replaced ([`special`]). An output that is a
//! character device (such as `/dev/null`), or a symbolic link to one, is written through: its
//! bytes are kept until the commit and then written to the device, which stays as it was. A
//! FIFO, a socket or a block device (or a link to one) is refused, and so is a file that has
//! become one between staging and the commit.

use std::collections::BTreeSet;
use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard};

use crate::error::{Error, Result};

#[derive(Default)]
struct Registry {
    temps: BTreeSet<PathBuf>,
    dirs: Vec<PathBuf>,
    exiting: bool,
}

static REGISTRY: Mutex<Registry> = Mutex::new(Registry {
    temps: BTreeSet::new(),
    dirs: Vec::new(),
    exiting: false,
});

/// Distinguishes the temporary files of concurrent writes from one process.
static COUNTER: AtomicU64 = AtomicU64::new(0);

fn registry() -> MutexGuard<'static, Registry> {
    REGISTRY.lock().unwrap_or_else(|p| p.into_inner())
}

fn interrupted() -> io::Error {
    io::Error::new(io::ErrorKind::Interrupted, "interrupted")
}

/// What an existing output path is when it is not a regular file or missing: written through
/// (a character device) or refused (with what it is).
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum Special {
    /// A character device, or a symbolic link to one: written through, never replaced.
    Device,
    /// A directory, FIFO, socket or block device (or a link to one): what it is, as in
    /// "`path` is a FIFO".
    Refused(String),
}

/// What `path` is when it exists and is not a regular file (links followed); `None` for a
/// regular file, a link to one, a dangling link and a missing path.
pub(crate) fn special(path: &Path) -> Option<Special> {
    let meta = fs::metadata(path).ok()?;
    let ft = meta.file_type();
    if ft.is_file() {
        return None;
    }
    let what = kind(&ft);
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_char_device() {
            return Some(Special::Device);
        }
    }
    let link = fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink());
    Some(Special::Refused(if link {
        let target = fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        format!("a symbolic link to {what} ({})", target.display())
    } else {
        what.to_string()
    }))
}

/// "a directory", "a FIFO", ...
fn kind(ft: &fs::FileType) -> &'static str {
    if ft.is_dir() {
        return "a directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            return "a FIFO";
        }
        if ft.is_socket() {
            return "a socket";
        }
        if ft.is_block_device() {
            return "a block device";
        }
        if ft.is_char_device() {
            return "a character device";
        }
    }
    "not a regular file"
}

/// The error of a write that would replace `what` at `path`.
pub(crate) fn refused(path: &Path, what: &str) -> Error {
    Error::output(
        path,
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("it is {what}, and pamip replaces only regular files"),
        ),
    )
}

/// Writes `bytes` through the character device at `path` (opened for writing, never created,
/// truncated or renamed).
pub(crate) fn write_through(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut f = OpenOptions::new().write(true).open(path)?;
    f.write_all(bytes)?;
    f.flush()
}

/// The temporary name for `path`: `.<file>.tmp-<pid>-<counter>` in the same directory.
pub(crate) fn temp_name(path: &Path) -> io::Result<PathBuf> {
    let name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "not a file name"))?;
    let mut tmp = std::ffi::OsString::from(".");
    tmp.push(name);
    tmp.push(format!(
        ".tmp-{}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    Ok(parent(path).join(tmp))
}

pub(crate) fn parent(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Creates `tmp` (which must not exist), registered so that an interrupt removes it.
pub(crate) fn create_temp(tmp: &Path) -> io::Result<File> {
    let mut r = registry();
    if r.exiting {
        return Err(interrupted());
    }
    let file = OpenOptions::new().write(true).create_new(true).open(tmp)?;
    r.temps.insert(tmp.to_path_buf());
    Ok(file)
}

/// Renames a registered temporary file over `path` (the registry locked: an interrupt waits).
pub(crate) fn rename_temp(tmp: &Path, path: &Path) -> io::Result<()> {
    let mut r = registry();
    if r.exiting {
        return Err(interrupted());
    }
    let result = fs::rename(tmp, path);
    if result.is_ok() {
        r.temps.remove(tmp);
    }
    result
}

/// Removes a registered temporary file (best effort).
pub(crate) fn remove_temp(tmp: &Path) {
    let mut r = registry();
    let _ = fs::remove_file(tmp);
    r.temps.remove(tmp);
}

/// Creates `dir` and its missing parents, returning those it created (deepest first); they are
/// removed by an interrupt if they are still empty then.
pub(crate) fn create_dirs(dir: &Path) -> io::Result<Vec<PathBuf>> {
    let mut missing = Vec::new();
    let mut d = Some(dir);
    while let Some(p) = d.filter(|p| !p.as_os_str().is_empty() && !p.exists()) {
        missing.push(p.to_path_buf());
        d = p.parent();
    }
    // Under the registry's lock: an interrupt waits until the new directories are registered
    // (created but not yet registered, one would be left behind, empty).
    let mut r = registry();
    let made = fs::create_dir_all(dir);
    r.dirs.extend(missing.iter().cloned());
    made.map(|()| missing)
}

/// Removes the directories in `dirs` (deepest first) that are empty (best effort): what a
/// failed write created and no longer needs.
pub(crate) fn remove_empty_dirs(dirs: &[PathBuf]) {
    for d in dirs {
        let _ = fs::remove_dir(d);
    }
}

/// Removes every registered temporary file and every still-empty directory a run created,
/// prints `message` (one line) and exits with `code`. Writers that try to create or rename a
/// temporary file from now on fail; a commit in progress finishes first.
pub fn exit_interrupted(message: &str, code: i32) -> ! {
    let mut r = registry();
    r.exiting = true;
    for tmp in std::mem::take(&mut r.temps) {
        let _ = fs::remove_file(tmp);
    }
    // Deepest first: `dirs` lists each run's directories from the deepest up.
    for dir in &r.dirs {
        let _ = fs::remove_dir(dir);
    }
    eprintln!("{message}");
    std::process::exit(code)
}

/// Writes `bytes` to the new temporary file `tmp` and flushes it to disk, carrying over the
/// permissions of an existing `path`.
pub(crate) fn fill_temp(mut file: File, path: &Path, bytes: &[u8]) -> io::Result<()> {
    file.write_all(bytes)?;
    if let Ok(meta) = fs::metadata(path) {
        if meta.is_file() {
            // Best effort: a file we may not chmod is still replaced.
            let _ = file.set_permissions(meta.permissions());
        }
    }
    file.sync_all()
}

/// Makes renames durable on Unix; failures are ignored (some file systems refuse it).
pub(crate) fn sync_dir(dir: &Path) {
    #[cfg(unix)]
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    #[cfg(not(unix))]
    let _ = dir;
}

/// Files staged to be committed together (see the module docs). `Sync`: stage from threads.
#[derive(Default)]
pub struct Batch {
    staged: Mutex<Vec<(PathBuf, PathBuf)>>,
    /// Character devices to write through at the commit, with their bytes.
    through: Mutex<Vec<(PathBuf, Vec<u8>)>>,
    /// Directories created for the staged files, removed again (when empty) if the batch is
    /// dropped or its commit fails.
    dirs: Mutex<Vec<PathBuf>>,
}

impl Batch {
    pub fn new() -> Batch {
        Batch::default()
    }

    /// Writes `bytes` to a temporary file beside `path` (creating the directory); nothing is
    /// replaced until [`Batch::commit`]. On failure nothing is left behind. A character device
    /// at `path` keeps the bytes for the commit instead; any other file that is not a regular
    /// one is refused.
    pub fn stage(&self, path: &Path, bytes: &[u8]) -> Result<()> {
        match special(path) {
            Some(Special::Device) => {
                self.through
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .push((path.to_path_buf(), bytes.to_vec()));
                return Ok(());
            }
            Some(Special::Refused(what)) => return Err(refused(path, &what)),
            None => {}
        }
        let fail = |e: io::Error| Error::output(path, e);
        let tmp = temp_name(path).map_err(fail)?;
        let made = create_dirs(&parent(path)).map_err(fail)?;
        self.dirs
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .extend(made);
        let file = create_temp(&tmp).map_err(fail)?;
        if let Err(e) = fill_temp(file, path, bytes) {
            remove_temp(&tmp);
            return Err(fail(e));
        }
        self.staged
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .push((tmp, path.to_path_buf()));
        Ok(())
    }

    /// Renames every staged file into place, in the order staged, with interrupts held off;
    /// the character devices are written first. A file that is no longer a regular one (or
    /// missing) fails the commit before anything is replaced. If a rename fails, the files not
    /// yet renamed are removed and the error names the file; the ones renamed before it stay
    /// (each is whole).
    pub fn commit(self) -> Result<()> {
        let staged = std::mem::take(&mut *self.staged.lock().unwrap_or_else(|p| p.into_inner()));
        let through = std::mem::take(&mut *self.through.lock().unwrap_or_else(|p| p.into_inner()));
        if staged.is_empty() && through.is_empty() {
            return Ok(());
        }
        let mut r = registry();
        if r.exiting {
            let first = staged.first().map_or(&through[0].0, |s| &s.1);
            return Err(Error::output(first, interrupted()));
        }
        let mut failure = staged.iter().find_map(|(_, path)| match special(path) {
            Some(Special::Refused(what)) => Some(refused(path, &what)),
            Some(Special::Device) => Some(refused(path, "a character device now")),
            None => None,
        });
        if failure.is_none() {
            failure = through.iter().find_map(|(path, bytes)| {
                write_through(path, bytes)
                    .err()
                    .map(|e| Error::output(path, e))
            });
        }
        let mut dirs = BTreeSet::new();
        for (tmp, path) in staged {
            if failure.is_some() {
                let _ = fs::remove_file(&tmp);
            } else if let Err(e) = fs::rename(&tmp, &path) {
                let _ = fs::remove_file(&tmp);
                failure = Some(Error::output(&path, e));
            } else {
                dirs.insert(parent(&path));
            }
            r.temps.remove(&tmp);
        }
        drop(r);
        dirs.iter().for_each(|d| sync_dir(d));
        let made = std::mem::take(&mut *self.dirs.lock().unwrap_or_else(|p| p.into_inner()));
        if failure.is_some() {
            remove_empty_dirs(&deepest_first(made));
        }
        failure.map_or(Ok(()), Err)
    }
}

impl Drop for Batch {
    fn drop(&mut self) {
        let staged = std::mem::take(&mut *self.staged.lock().unwrap_or_else(|p| p.into_inner()));
        for (tmp, _) in staged {
            remove_temp(&tmp);
        }
        let made = std::mem::take(&mut *self.dirs.lock().unwrap_or_else(|p| p.into_inner()));
        remove_empty_dirs(&deepest_first(made));
    }
}

/// Directories ordered so that a child comes before its parent.
fn deepest_first(mut dirs: Vec<PathBuf>) -> Vec<PathBuf> {
    dirs.sort_by_key(|d| std::cmp::Reverse(d.components().count()));
    dirs.dedup();
    dirs
}
