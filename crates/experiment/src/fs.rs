//! Writing files so that an interrupted run never leaves one half-written.

use crate::RunError;
use std::path::Path;

/// The largest input file rotorlab reads whole (a scenario, a sweep or tuning spec, a contenders
/// file, a battery, a sweep.json), bytes. Parsed TOML costs about 50x its size in memory, so
/// this bounds a file's parse to about 0.8 GB; the largest shipped input is a few kB.
pub const MAX_INPUT_BYTES: u64 = 16 << 20;

/// Reads an input file whole, refused (with the reason, to be prefixed by the caller's key or
/// flag) when it is not a regular file (a FIFO, /dev/zero, a folder) or is larger than
/// `MAX_INPUT_BYTES`: checked before reading, and the read itself stops there (a file that
/// grows while it is read).
pub fn read_input(path: &Path) -> Result<String, String> {
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read `{}`: {e}", path.display()))?;
    if !meta.is_file() {
        return Err(format!("`{}` is not a regular file", path.display()));
    }
    let too_big = || format!("`{}` is larger than the {MAX_INPUT_BYTES}-byte limit of an input file", path.display());
    if meta.len() > MAX_INPUT_BYTES {
        return Err(too_big());
    }
    let f = std::fs::File::open(path).map_err(|e| format!("cannot read `{}`: {e}", path.display()))?;
    let mut text = String::new();
    std::io::Read::read_to_string(&mut std::io::Read::take(f, MAX_INPUT_BYTES + 1), &mut text)
        .map_err(|e| format!("cannot read `{}`: {e}", path.display()))?;
    if text.len() as u64 > MAX_INPUT_BYTES {
        return Err(too_big());
    }
    Ok(text)
}

/// Writes `path` through a temporary file in the same folder, then renamed over it: a killed
/// process leaves the old file or the new one, never half of one (the kernel keeps what was
/// written). Not synced to the disk: after a power loss a file written in the last seconds may
/// be lost (docs/reliability.md). Outputs (logs, metrics, figures, reports) go this way; what a
/// resumed run relies on goes through `write_atomic_durable`.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> Result<(), RunError> {
    write_through_temporary(path, write, false)
}

/// `write_atomic`, with the file synced to the disk before the rename (a power loss too leaves
/// the old file or the new one): for the state a resumed run reads (a sweep's `sweep.json` and
/// header, the tuning checkpoint).
pub fn write_atomic_durable(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> Result<(), RunError> {
    write_through_temporary(path, write, true)
}

fn write_through_temporary(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
    sync: bool,
) -> Result<(), RunError> {
    let (tmp, mut f) = Temporary::create(path)?;
    write(&mut f).map_err(|e| RunError::io(path, e))?;
    tmp.commit(f, sync)
}

/// A file being written under a temporary name in its folder (`.NAME.tmpPID`): `commit` renames
/// it over its path; dropped before that (an error, a panic), the temporary is removed. What
/// `write_atomic` writes through, and what a file written while the vehicle flies (a run's CSV,
/// `run_folder::stream_csv`) is held in until the flight is over.
#[derive(Debug)]
pub struct Temporary {
    path: std::path::PathBuf,
    tmp: std::path::PathBuf,
    committed: bool,
}

impl Temporary {
    /// Creates the temporary for `path` (and `path`'s folder if need be), and opens it.
    pub fn create(path: &Path) -> Result<(Self, std::fs::File), RunError> {
        let io = |source| RunError::io(path, source);
        let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        if let Some(file) = dir.ancestors().find(|a| a.is_file()) {
            return Err(RunError::Input(format!(
                "`{}` is a file, not a folder: choose another output folder",
                file.display()
            )));
        }
        std::fs::create_dir_all(dir).map_err(io)?;
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        remove_stale_temporaries(dir, &name);
        let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
        let file = std::fs::File::create(&tmp).map_err(io)?;
        Ok((Self { path: path.to_path_buf(), tmp, committed: false }, file))
    }

    /// Closes `file` (the temporary's, synced to the disk first where `sync`) and renames it over
    /// the path.
    pub fn commit(mut self, file: std::fs::File, sync: bool) -> Result<(), RunError> {
        let io = |source| RunError::io(&self.path, source);
        if sync {
            file.sync_all().map_err(io)?;
        }
        drop(file);
        std::fs::rename(&self.tmp, &self.path).map_err(io)?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for Temporary {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// The lock file every writer of an output folder holds (docs/reliability.md, "One writer a
/// folder").
pub const LOCK_FILE: &str = ".rotorlab.lock";

/// An exclusive advisory lock (`flock`) on an output folder, held for as long as this lives: a
/// second rotorlab process writing into the same folder (two sweeps into one `--out`, a sweep and
/// its own `--resume`) is refused instead of interleaving rows. The kernel releases the lock when
/// the process ends however it ends, so a kill -9 never leaves a stale lock; the lock file itself
/// (`LOCK_FILE`, holding the writer's pid) is removed when the lock is dropped.
#[derive(Debug)]
pub struct FolderLock {
    path: std::path::PathBuf,
    _file: std::fs::File,
}

impl FolderLock {
    /// Locks `dir` (created if need be) for this process, or refuses naming the holder's pid.
    pub fn acquire(dir: &Path) -> Result<Self, RunError> {
        if let Some(file) = dir.ancestors().find(|a| a.is_file()) {
            return Err(RunError::Input(format!(
                "`{}` is a file, not a folder: choose another output folder",
                file.display()
            )));
        }
        std::fs::create_dir_all(dir).map_err(|e| RunError::io(dir, e))?;
        let path = dir.join(LOCK_FILE);
        let io = |e| RunError::io(&path, e);
        // A holder that drops its lock removes the file: a lock taken on a file that is no longer
        // the one at `path` (removed, then created again by a third writer) is taken again.
        for _ in 0..100 {
            let mut file = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(io)?;
            match file.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    let mut holder = String::new();
                    let _ = std::io::Read::read_to_string(&mut file, &mut holder);
                    let holder = holder.trim();
                    let who = if holder.is_empty() { "another process".to_string() } else { format!("pid {holder}") };
                    return Err(RunError::Input(format!(
                        "`{}` is being written by another rotorlab ({who}): wait for it to end, or choose another output folder",
                        dir.display()
                    )));
                }
                Err(std::fs::TryLockError::Error(e)) => return Err(io(e)),
            }
            if !same_file(&file, &path) {
                continue;
            }
            file.set_len(0).map_err(io)?;
            std::io::Write::write_all(&mut file, format!("{}\n", std::process::id()).as_bytes()).map_err(io)?;
            return Ok(Self { path, _file: file });
        }
        Err(RunError::Input(format!(
            "`{}`: its lock file keeps being replaced: another writer is busy there",
            dir.display()
        )))
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // Removed while still held: a writer that opened it before can no longer lock it as the
        // file at `path` (`same_file`).
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Whether the open `file` is the file now at `path`.
#[cfg(unix)]
fn same_file(file: &std::fs::File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// Whether the open `file` is the file now at `path` (without inode numbers: assumed).
#[cfg(not(unix))]
fn same_file(_file: &std::fs::File, path: &Path) -> bool {
    path.exists()
}

/// A short fingerprint of a text (64-bit FNV-1a, hex): what sweep.json and the tuning
/// checkpoint compare to refuse rows of another spec.
pub fn fingerprint(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100_0000_01b3);
    }
    format!("{h:016x}")
}

/// `write_atomic` of a whole string.
pub fn write_text(path: &Path, text: &str) -> Result<(), RunError> {
    write_atomic(path, |f| std::io::Write::write_all(f, text.as_bytes()))
}

/// `write_atomic_durable` of a whole string.
pub fn write_text_durable(path: &Path, text: &str) -> Result<(), RunError> {
    write_atomic_durable(path, |f| std::io::Write::write_all(f, text.as_bytes()))
}

/// Removes `.{name}.tmp<pid>` files in `dir` left by a process that no longer runs (a kill
/// between create and rename). Another live process's temporary is left alone.
fn remove_stale_temporaries(dir: &Path, name: &str) {
    let prefix = format!(".{name}.tmp");
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let f = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = f.strip_prefix(&prefix).and_then(|p| p.parse::<u32>().ok()) else { continue };
        let alive = pid == std::process::id() || Path::new(&format!("/proc/{pid}")).exists();
        if !alive {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_locked_folder_refuses_a_second_writer_naming_the_first_and_frees_on_drop() {
        let d = std::env::temp_dir().join(format!("rotorlab-lock-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        let first = FolderLock::acquire(&d).unwrap();
        // flock locks belong to open files: a second open in the same process conflicts too.
        let e = FolderLock::acquire(&d).unwrap_err().to_string();
        assert!(e.contains(&format!("pid {}", std::process::id())), "{e}");
        drop(first);
        assert!(!d.join(LOCK_FILE).exists());
        let again = FolderLock::acquire(&d).unwrap();
        drop(again);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn stale_temporaries_of_dead_processes_are_removed_and_live_ones_kept() {
        let d = std::env::temp_dir().join(format!("rotorlab-fs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        // A pid above the kernel's pid_max (4194304) never runs.
        let dead = d.join(".summary.md.tmp4999999");
        let live = d.join(format!(".summary.md.tmp{}", std::process::id()));
        std::fs::write(&dead, "half").unwrap();
        write_text(&d.join("summary.md"), "whole").unwrap();
        assert!(!dead.exists());
        assert!(!live.exists(), "our own temporary was renamed into place");
        assert_eq!(std::fs::read_to_string(d.join("summary.md")).unwrap(), "whole");
    }
}
