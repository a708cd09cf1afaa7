//! Writing files so that an interrupted run never leaves one half-written.

use crate::RunError;
use std::path::Path;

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
