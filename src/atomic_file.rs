//! Atomic file replacement, shared by every writer in the crate (PNGs, fields, stage scripts):
//! the bytes go to a temporary file beside the target, are flushed to disk, and only then renamed
//! over it, so a failed write (full disk, read-only directory, crash) leaves the old file intact.

use std::fs::{self, File};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// Options for [`write_atomic`].
#[derive(Clone, Copy, Debug, Default)]
pub struct AtomicOptions {
    /// Keep the file being replaced as `<name>.bak` beside it.
    pub keep_backup: bool,
}

/// The temporary path used beside `path` while writing.
fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = format!(".{name}.tmp-{}", std::process::id());
    path.with_file_name(tmp)
}

/// The backup path kept by [`AtomicOptions::keep_backup`].
pub fn backup_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!("{name}.bak"))
}

/// Writes `bytes` to `path` atomically. On error the target is untouched and the temporary file is
/// removed.
pub fn write_atomic(path: &Path, bytes: &[u8], options: AtomicOptions) -> io::Result<()> {
    let tmp = temp_path(path);
    let result = (|| {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        if options.keep_backup && path.exists() {
            fs::copy(path, backup_path(path))?;
        }
        fs::rename(&tmp, path)?;
        // The rename is only durable once the directory entry is; failing to sync it is not an
        // error of the write itself (some filesystems do not support it).
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty())
            && let Ok(d) = File::open(dir)
        {
            let _ = d.sync_all();
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}
