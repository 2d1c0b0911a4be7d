//! File output that never leaves a half-written file behind: every writer renders into a
//! temporary file in the destination folder and renames it over the target (atomic on POSIX).
//! A command that writes a folder of files does so as one transaction ([`OutputSet`]): into a
//! staging folder beside the target, renamed into place only when everything succeeded.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

/// An I/O failure that names the file it concerns.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {source}")]
pub struct IoError {
    pub path: PathBuf,
    #[source]
    pub source: std::io::Error,
}

impl IoError {
    pub fn new(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self {
            path: path.into(),
            source,
        }
    }
}

/// Create a folder and its parents.
pub fn create_dir_all(dir: &Path) -> Result<(), IoError> {
    fs::create_dir_all(dir).map_err(|e| IoError::new(dir, e))
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// Write `bytes` to `path` atomically (temporary file in the same folder, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Render into a temporary file with `f`, then rename it to `path`. On error the temporary file
/// is removed and `path` keeps its previous content.
pub fn write_atomic_with<F>(path: &Path, f: F) -> Result<(), IoError>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    if let Some(parent) = path.parent() {
        if !parent.as_os_str().is_empty() {
            create_dir_all(parent)?;
        }
    }
    if let Ok(m) = fs::symlink_metadata(path) {
        if m.file_type().is_symlink() || !m.is_file() {
            let what = if m.file_type().is_symlink() {
                "a symbolic link"
            } else {
                "not a regular file"
            };
            return Err(IoError::new(
                path,
                std::io::Error::other(format!("is {what}; refusing to replace it")),
            ));
        }
    }
    let tmp = temp_path(path);
    register_cleanup(&tmp);
    let result = (|| {
        let file = fs::File::create(&tmp)?;
        let mut w = std::io::BufWriter::new(file);
        f(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        fs::rename(&tmp, path)
    })();
    unregister_cleanup(&tmp);
    if let Err(e) = result {
        let _ = fs::remove_file(&tmp);
        return Err(IoError::new(path, e));
    }
    Ok(())
}

/// Serialize `value` as pretty JSON to `path`, atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), IoError> {
    let text = serde_json::to_string_pretty(value).map_err(|e| IoError::new(path, std::io::Error::other(e)))?;
    write_atomic(path, (text + "\n").as_bytes())
}

/// Write a CSV file atomically: `header` then each row, all fields already formatted.
pub fn write_csv<I, R, S>(path: &Path, header: &[&str], rows: I) -> Result<(), IoError>
where
    I: IntoIterator<Item = R>,
    R: IntoIterator<Item = S>,
    S: AsRef<[u8]>,
{
    // Rows stream into the temporary file (no copy of the table in memory).
    write_atomic_with(path, |out| {
        let mut w = csv::Writer::from_writer(out);
        w.write_record(header).map_err(std::io::Error::other)?;
        for row in rows {
            w.write_record(row).map_err(std::io::Error::other)?;
        }
        w.flush()
    })
}

/// Format a float for CSV output: shortest representation that round-trips (deterministic).
pub fn fmt_f64(v: f64) -> String {
    format!("{v}")
}

// ---------------------------------------------------------------------------------------------
// Transactional output sets.
// ---------------------------------------------------------------------------------------------

/// Paths removed when the process is stopped by Ctrl-C / SIGTERM (staging folders, lock files,
/// temporary files of in-flight atomic writes).
static CLEANUP: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

fn register_cleanup(p: &Path) {
    if let Ok(mut v) = CLEANUP.lock() {
        v.push(p.to_path_buf());
    }
}

fn unregister_cleanup(p: &Path) {
    if let Ok(mut v) = CLEANUP.lock() {
        if let Some(i) = v.iter().rposition(|x| x == p) {
            v.remove(i);
        }
    }
}

/// An old set moved aside by a `--force` commit in progress: `(moved, target)`. Put back if
/// the process is stopped before the new set is in place.
static RESTORE: std::sync::Mutex<Option<(PathBuf, PathBuf)>> = std::sync::Mutex::new(None);

fn set_restore(v: Option<(PathBuf, PathBuf)>) {
    if let Ok(mut r) = RESTORE.lock() {
        *r = v;
    }
}

/// Remove every registered staging folder, lock and temporary file (called by the signal
/// handler before the process exits).
pub fn cleanup_all() {
    if let Ok(mut r) = RESTORE.lock() {
        if let Some((old, target)) = r.take() {
            if fs::symlink_metadata(&target).is_err() {
                let _ = fs::rename(&old, &target);
            }
        }
    }
    let paths: Vec<PathBuf> = match CLEANUP.lock() {
        Ok(mut v) => std::mem::take(&mut *v),
        Err(_) => return,
    };
    // Staging folders and temporaries first, locks last (reverse registration order).
    for p in paths.iter().rev() {
        match fs::symlink_metadata(p) {
            Ok(m) if m.is_dir() => {
                let _ = fs::remove_dir_all(p);
            }
            Ok(_) => {
                let _ = fs::remove_file(p);
            }
            Err(_) => {}
        }
    }
}

/// Install a Ctrl-C / SIGTERM handler that removes the staging folders, locks and temporary
/// files of this process and exits with status 130. Call once, from `main`.
pub fn install_signal_cleanup() {
    let _ = ctrlc::set_handler(|| {
        cleanup_all();
        eprintln!("interrupted: staging folder removed, no output written");
        std::process::exit(130);
    });
}

/// Why an output set could not be started or committed.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error(transparent)]
    Io(#[from] IoError),
    #[error("{}: is a symbolic link; refusing to write output through it", .0.display())]
    Symlink(PathBuf),
    #[error("{}: exists and is not a folder (a file, device or socket); give a folder path for --out", .0.display())]
    NotAFolder(PathBuf),
    #[error("{}: exists and is not a regular file (a folder, device or socket); refusing to replace it", .0.display())]
    NotAFile(PathBuf),
    #[error("{}: folder is not empty; pass --force to replace the whole output set", .0.display())]
    NotEmpty(PathBuf),
    #[error("{}: file exists; pass --force to replace it", .0.display())]
    FileExists(PathBuf),
    #[error("{}: is the working folder or one above it; give a folder of its own for the output", .0.display())]
    ContainsCwd(PathBuf),
    #[error("{}: another run (pid {pid}) is writing this folder (lock {}; remove it if no such run is active)", target.display(), lock.display())]
    Locked {
        target: PathBuf,
        lock: PathBuf,
        pid: String,
    },
}

/// Refuse to replace `path` when it exists and is a symbolic link or not a regular file.
pub fn check_file_target(path: &Path) -> Result<(), OutputError> {
    match fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => Err(OutputError::Symlink(path.to_path_buf())),
        Ok(m) if !m.is_file() => Err(OutputError::NotAFile(path.to_path_buf())),
        _ => Ok(()),
    }
}

/// A single output file, protected as an output folder is: a symbolic link or a non-file is
/// refused ([`check_file_target`]); an existing file is refused unless `force` (the file is then
/// replaced atomically by the writer, [`write_atomic`]).
pub fn check_new_file(path: &Path, force: bool) -> Result<(), OutputError> {
    check_file_target(path)?;
    if !force && fs::symlink_metadata(path).is_ok() {
        return Err(OutputError::FileExists(path.to_path_buf()));
    }
    Ok(())
}

fn sibling(target: &Path, suffix: &str) -> PathBuf {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    target.with_file_name(format!(".{name}.{suffix}"))
}

fn pid_alive(pid: &str) -> bool {
    match pid.trim().parse::<u32>() {
        Ok(p) if p == std::process::id() => true,
        Ok(p) => {
            if Path::new("/proc/self/stat").exists() {
                // Gone, or a zombie (killed, not yet reaped): the lock is stale.
                match fs::read_to_string(format!("/proc/{p}/stat")) {
                    Ok(stat) => !matches!(
                        stat.rsplit(')').next().and_then(|r| r.split_whitespace().next()),
                        Some("Z" | "X")
                    ),
                    Err(_) => false,
                }
            } else {
                true // cannot tell: treat the lock as held
            }
        }
        Err(_) => false,
    }
}

/// A set of output files written as one transaction: the command writes into a staging folder
/// beside the target (`.NAME.staging-PID`), and [`OutputSet::commit`] renames it into place.
/// A lock file `.NAME.lock` (holding the pid) keeps a second run from writing the same target;
/// a lock whose process is gone is taken over. Dropping an uncommitted set (error, panic
/// unwinding) removes the staging folder and the lock; Ctrl-C / SIGTERM does the same through
/// [`install_signal_cleanup`]. A non-empty target is refused unless `force`, which replaces the
/// whole set; symbolic links, files and devices as targets are refused.
#[derive(Debug)]
pub struct OutputSet {
    target: PathBuf,
    staging: PathBuf,
    lock: PathBuf,
    force: bool,
    done: bool,
}

impl OutputSet {
    /// Check the target, take the lock and create an empty staging folder.
    pub fn begin(target: &Path, force: bool) -> Result<Self, OutputError> {
        let target = if target.as_os_str().is_empty() {
            PathBuf::from(".")
        } else {
            target.to_path_buf()
        };
        // `x/.` or `x/..` have no usable file name: resolve them.
        let target = if target.file_name().is_none() {
            fs::canonicalize(&target).map_err(|e| IoError::new(&target, e))?
        } else {
            target
        };
        Self::check_target(&target, force)?;
        if let Some(parent) = target.parent() {
            if !parent.as_os_str().is_empty() {
                create_dir_all(parent)?;
            }
        }
        let lock = sibling(&target, "lock");
        Self::take_lock(&target, &lock)?;
        let staging = sibling(&target, &format!("staging-{}", std::process::id()));
        let mut set = Self {
            target,
            staging: staging.clone(),
            lock,
            force,
            done: false,
        };
        if fs::symlink_metadata(&staging).is_ok() {
            fs::remove_dir_all(&staging).map_err(|e| IoError::new(&staging, e))?;
        }
        register_cleanup(&staging);
        if let Err(e) = fs::create_dir(&staging) {
            set.done = false;
            return Err(IoError::new(&staging, e).into());
        }
        Ok(set)
    }

    fn check_target(target: &Path, force: bool) -> Result<(), OutputError> {
        // Replacing the working folder or one above it would delete the inputs beside it.
        if let (Ok(t), Ok(cwd)) = (fs::canonicalize(target), std::env::current_dir()) {
            if cwd.starts_with(&t) {
                return Err(OutputError::ContainsCwd(target.to_path_buf()));
            }
        }
        match fs::symlink_metadata(target) {
            Ok(m) if m.file_type().is_symlink() => Err(OutputError::Symlink(target.to_path_buf())),
            Ok(m) if !m.is_dir() => Err(OutputError::NotAFolder(target.to_path_buf())),
            Ok(_) => {
                let mut it = fs::read_dir(target).map_err(|e| IoError::new(target, e))?;
                if it.next().is_some() && !force {
                    Err(OutputError::NotEmpty(target.to_path_buf()))
                } else {
                    Ok(())
                }
            }
            Err(_) => Ok(()),
        }
    }

    fn take_lock(target: &Path, lock: &Path) -> Result<(), OutputError> {
        for _ in 0..2 {
            match fs::OpenOptions::new().write(true).create_new(true).open(lock) {
                Ok(mut f) => {
                    register_cleanup(lock);
                    f.write_all(format!("{}\n", std::process::id()).as_bytes())
                        .map_err(|e| IoError::new(lock, e))?;
                    return Ok(());
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let pid = fs::read_to_string(lock).unwrap_or_default();
                    if pid_alive(&pid) {
                        return Err(OutputError::Locked {
                            target: target.to_path_buf(),
                            lock: lock.to_path_buf(),
                            pid: pid.trim().to_string(),
                        });
                    }
                    // Stale lock of a process that is gone (killed with SIGKILL): take it over
                    // and remove what that run left beside the target.
                    let _ = fs::remove_file(lock);
                    if let Ok(p) = pid.trim().parse::<u32>() {
                        let _ = fs::remove_dir_all(sibling(target, &format!("staging-{p}")));
                        // A set moved aside by a commit that was cut short goes back in place.
                        let old = sibling(target, &format!("old-{p}"));
                        if fs::symlink_metadata(&old).is_ok() {
                            if fs::symlink_metadata(target).is_err() {
                                let _ = fs::rename(&old, target);
                            } else {
                                let _ = fs::remove_dir_all(&old);
                            }
                        }
                    }
                }
                Err(e) => return Err(IoError::new(lock, e).into()),
            }
        }
        Err(OutputError::Locked {
            target: target.to_path_buf(),
            lock: lock.to_path_buf(),
            pid: "?".into(),
        })
    }

    /// The staging folder the command writes into.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// The final folder.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// The final location of a path inside the staging folder (other paths unchanged).
    pub fn final_path(&self, p: &Path) -> PathBuf {
        match p.strip_prefix(&self.staging) {
            Ok(rel) if rel.as_os_str().is_empty() => self.target.clone(),
            Ok(rel) => self.target.join(rel),
            Err(_) => p.to_path_buf(),
        }
    }

    /// Replace the staging folder's path by the target's in text meant for the user.
    pub fn final_text(&self, text: &str) -> String {
        text.replace(&*self.staging.to_string_lossy(), &self.target.to_string_lossy())
    }

    /// Rename the staging folder into place (replacing the old set under `force`) and release
    /// the lock. Returns the final folder.
    pub fn commit(mut self) -> Result<PathBuf, OutputError> {
        Self::check_target(&self.target, self.force)?;
        let io = |p: &Path, e| OutputError::Io(IoError::new(p, e));
        let old = sibling(&self.target, &format!("old-{}", std::process::id()));
        let had_old = match fs::symlink_metadata(&self.target) {
            Ok(_) => {
                // Empty folder: just remove it; a used one (only with --force): move it aside.
                if fs::remove_dir(&self.target).is_err() {
                    if fs::symlink_metadata(&old).is_ok() {
                        fs::remove_dir_all(&old).map_err(|e| io(&old, e))?;
                    }
                    set_restore(Some((old.clone(), self.target.clone())));
                    if let Err(e) = fs::rename(&self.target, &old) {
                        set_restore(None);
                        return Err(io(&self.target, e));
                    }
                    true
                } else {
                    false
                }
            }
            Err(_) => false,
        };
        if let Err(e) = fs::rename(&self.staging, &self.target) {
            if had_old {
                let _ = fs::rename(&old, &self.target);
            }
            set_restore(None);
            return Err(io(&self.target, e));
        }
        set_restore(None);
        unregister_cleanup(&self.staging);
        if had_old {
            let _ = fs::remove_dir_all(&old);
        }
        if let Some(parent) = self.target.parent() {
            if let Ok(d) = fs::File::open(if parent.as_os_str().is_empty() {
                Path::new(".")
            } else {
                parent
            }) {
                let _ = d.sync_all();
            }
        }
        let _ = fs::remove_file(&self.lock);
        unregister_cleanup(&self.lock);
        self.done = true;
        Ok(self.target.clone())
    }
}

impl Drop for OutputSet {
    fn drop(&mut self) {
        if !self.done {
            let _ = fs::remove_dir_all(&self.staging);
            unregister_cleanup(&self.staging);
            let _ = fs::remove_file(&self.lock);
            unregister_cleanup(&self.lock);
        }
    }
}

/// Serde helper: a number that JSON writes as `null` when it is not finite reads back as NaN.
pub fn nullable_f64<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(<Option<f64> as serde::Deserialize>::deserialize(d)?.unwrap_or(f64::NAN))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(fs::read_to_string(&p).unwrap(), "two");
        let failed = write_atomic_with(&p, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("boom"))
        });
        assert!(failed.is_err());
        assert_eq!(fs::read_to_string(&p).unwrap(), "two");
        let names: Vec<_> = fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1, "temporary file left behind");
    }

    fn names(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn output_set_commits_whole_sets_and_leaves_nothing_on_failure() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out");
        // A dropped (failed) set leaves neither the target nor a staging folder or lock.
        {
            let set = OutputSet::begin(&target, false).unwrap();
            write_atomic(&set.path().join("a.txt"), b"1").unwrap();
            assert_eq!(
                names(dir.path()),
                [".out.lock", &format!(".out.staging-{}", std::process::id())]
            );
        }
        assert!(names(dir.path()).is_empty());
        // Commit renames the staging folder into place.
        let set = OutputSet::begin(&target, false).unwrap();
        write_atomic(&set.path().join("a.txt"), b"1").unwrap();
        write_atomic(&set.path().join("sub/b.txt"), b"2").unwrap();
        assert_eq!(set.final_path(&set.path().join("sub")), target.join("sub"));
        assert_eq!(set.commit().unwrap(), target);
        assert_eq!(names(dir.path()), ["out"]);
        assert_eq!(names(&target), ["a.txt", "sub"]);
        // A used target is refused without force; with force the old set is replaced whole.
        assert!(matches!(
            OutputSet::begin(&target, false),
            Err(OutputError::NotEmpty(_))
        ));
        let set = OutputSet::begin(&target, true).unwrap();
        write_atomic(&set.path().join("c.txt"), b"3").unwrap();
        set.commit().unwrap();
        assert_eq!(names(&target), ["c.txt"]);
        assert_eq!(names(dir.path()), ["out"]);
        // An empty existing folder is fine without force.
        let empty = dir.path().join("empty");
        fs::create_dir(&empty).unwrap();
        let set = OutputSet::begin(&empty, false).unwrap();
        write_atomic(&set.path().join("x"), b"x").unwrap();
        set.commit().unwrap();
        assert_eq!(names(&empty), ["x"]);
    }

    #[test]
    fn output_set_refuses_links_files_and_a_held_lock() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("f");
        fs::write(&file, b"keep").unwrap();
        assert!(matches!(OutputSet::begin(&file, true), Err(OutputError::NotAFolder(_))));
        let link = dir.path().join("l");
        std::os::unix::fs::symlink(dir.path(), &link).unwrap();
        assert!(matches!(OutputSet::begin(&link, true), Err(OutputError::Symlink(_))));
        assert!(write_atomic(&link, b"x").is_err());
        assert!(check_file_target(&link).is_err());
        let target = dir.path().join("out");
        let first = OutputSet::begin(&target, false).unwrap();
        match OutputSet::begin(&target, true) {
            Err(OutputError::Locked { pid, .. }) => assert_eq!(pid, std::process::id().to_string()),
            other => panic!("{other:?}"),
        }
        drop(first);
        // A stale lock (no such process) is taken over.
        fs::write(dir.path().join(".out.lock"), "4294967295\n").unwrap();
        OutputSet::begin(&target, false).unwrap().commit().unwrap();
        assert_eq!(fs::read_to_string(&file).unwrap(), "keep");
    }
}
