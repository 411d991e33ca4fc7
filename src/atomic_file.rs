//! Atomic file replacement, shared by every writer in the crate (PNGs, fields, stage scripts):
//! the bytes go to a temporary file beside the target, are flushed to disk, and only then renamed
//! over it, so a failed write (full disk, read-only directory, crash) leaves the old file intact.
//! A link keeps pointing at the file it names, and a device or pipe (`/dev/null`, `/dev/stdout`)
//! is written into rather than replaced. It owns only the writing, not what the bytes are.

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
///
/// What `path` names decides how: a regular file (or none yet) is replaced by a rename; through a
/// symbolic link, the file the link names is replaced and the link stays; a device, pipe or socket
/// (`/dev/null`, `/dev/stdout`, a FIFO) is written into, since renaming a file over it would
/// replace the node itself (as root, even `/dev/null`); a directory is refused.
pub fn write_atomic(path: &Path, bytes: &[u8], options: AtomicOptions) -> io::Result<()> {
    let is_link = fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink());
    match fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(io::Error::new(io::ErrorKind::IsADirectory, "is a directory")),
        Ok(m) if !m.is_file() => write_into(path, bytes),
        Ok(m) if is_link => replace(&fs::canonicalize(path)?, bytes, options, Some(m.permissions())),
        Ok(m) => replace(path, bytes, options, Some(m.permissions())),
        // A link to nothing yet: creating through it makes the file it names, and there is no
        // old content to keep.
        Err(_) if is_link => write_into(path, bytes),
        Err(_) => replace(path, bytes, options, None),
    }
}

/// Writes into an existing node that is not a regular file, or through a dangling link.
fn write_into(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut f = fs::OpenOptions::new().write(true).create(true).truncate(true).open(path)?;
    f.write_all(bytes)?;
    f.flush()
}

/// The rename: the bytes go to a temporary file beside `path` (with the permissions of the file
/// it replaces, if any), are synced, and are renamed over it.
fn replace(path: &Path, bytes: &[u8], options: AtomicOptions, permissions: Option<fs::Permissions>) -> io::Result<()> {
    let tmp = temp_path(path);
    let result = (|| {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        if let Some(p) = permissions {
            fs::set_permissions(&tmp, p)?;
        }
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

#[cfg(all(test, unix))]
mod tests {
    use super::*;
    use std::os::unix::fs::{FileTypeExt, PermissionsExt, symlink};

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("caldera-atomic-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).expect("temp dir");
        d
    }

    #[test]
    fn a_file_is_replaced_with_its_permissions_kept() {
        let d = dir("file");
        let p = d.join("a.txt");
        fs::write(&p, "old").unwrap();
        fs::set_permissions(&p, fs::Permissions::from_mode(0o600)).unwrap();
        write_atomic(&p, b"new", AtomicOptions { keep_backup: true }).expect("write");
        assert_eq!(fs::read_to_string(&p).unwrap(), "new");
        assert_eq!(fs::metadata(&p).unwrap().permissions().mode() & 0o777, 0o600);
        assert_eq!(fs::read_to_string(backup_path(&p)).unwrap(), "old");
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn through_a_link_the_linked_file_is_replaced_and_the_link_stays() {
        let d = dir("link");
        let real = d.join("real.txt");
        let link = d.join("link.txt");
        fs::write(&real, "old").unwrap();
        symlink(&real, &link).unwrap();
        write_atomic(&link, b"new", AtomicOptions { keep_backup: true }).expect("write");
        assert!(fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "the link was replaced");
        assert_eq!(fs::read_to_string(&real).unwrap(), "new");
        assert_eq!(fs::read_to_string(backup_path(&real)).unwrap(), "old");
        // A link to a file not there yet makes that file.
        let dangling = d.join("dangling.txt");
        symlink(d.join("later.txt"), &dangling).unwrap();
        write_atomic(&dangling, b"made", AtomicOptions::default()).expect("write");
        assert!(fs::symlink_metadata(&dangling).unwrap().file_type().is_symlink());
        assert_eq!(fs::read_to_string(d.join("later.txt")).unwrap(), "made");
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn a_pipe_is_written_into_not_replaced() {
        use std::io::Read;
        use std::os::unix::fs::OpenOptionsExt;
        let d = dir("fifo");
        let fifo = d.join("fifo");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        assert!(made.is_ok_and(|s| s.success()), "mkfifo failed");
        // Opened for reading without blocking, so that the write finds a reader and a write that
        // went elsewhere fails the test instead of hanging it.
        let mut reader = fs::OpenOptions::new().read(true).custom_flags(libc::O_NONBLOCK).open(&fifo).expect("open");
        write_atomic(&fifo, b"through the pipe", AtomicOptions::default()).expect("write");
        let mut got = Vec::new();
        let _ = reader.read_to_end(&mut got);
        assert_eq!(got, b"through the pipe");
        assert!(fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo(), "the pipe was replaced");
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn a_directory_is_refused_and_left_alone() {
        let d = dir("dir");
        let target = d.join("sub");
        fs::create_dir(&target).unwrap();
        fs::write(target.join("inside"), "kept").unwrap();
        let e = write_atomic(&target, b"x", AtomicOptions::default()).expect_err("wrote over a directory");
        assert_eq!(e.kind(), io::ErrorKind::IsADirectory);
        assert_eq!(fs::read_to_string(target.join("inside")).unwrap(), "kept");
        let _ = fs::remove_dir_all(&d);
    }
}
