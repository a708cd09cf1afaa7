//! Writing files so that an interrupted run never leaves one half-written.

use crate::RunError;
use std::path::Path;

/// Writes `path` through a temporary file in the same folder, synced, then renamed over it.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> Result<(), RunError> {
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
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        write(&mut f)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    Ok(())
}

/// `write_atomic` of a whole string.
pub fn write_text(path: &Path, text: &str) -> Result<(), RunError> {
    write_atomic(path, |f| std::io::Write::write_all(f, text.as_bytes()))
}
