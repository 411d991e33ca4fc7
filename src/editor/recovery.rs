//! Not losing work: the latest script of every open document is kept in memory, written to its
//! recovery file every ~30 s and from the panic hook, and offered back on the next start. The
//! recovery file is `caldera-recovery.rhai` in the user's cache folder (or `CALDERA_RECOVERY`).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, Once};

use crate::atomic_file::{AtomicOptions, write_atomic};

static LATEST: Mutex<Option<HashMap<PathBuf, String>>> = Mutex::new(None);
static HOOK: Once = Once::new();

/// Where unsaved work goes by default.
pub fn default_path() -> PathBuf {
    if let Some(p) = std::env::var_os("CALDERA_RECOVERY") {
        return PathBuf::from(p);
    }
    let base = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .unwrap_or_else(std::env::temp_dir);
    base.join("caldera").join("caldera-recovery.rhai")
}

/// Remembers `script` as the latest state for the recovery file `path`.
pub fn remember(path: &Path, script: String) {
    let mut g = LATEST.lock().unwrap_or_else(|e| e.into_inner());
    g.get_or_insert_with(HashMap::new).insert(path.to_path_buf(), script);
}

/// Forgets `path` (the work was saved or discarded) and removes its file.
pub fn forget(path: &Path) {
    let mut g = LATEST.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(m) = g.as_mut() {
        m.remove(path);
    }
    let _ = std::fs::remove_file(path);
}

/// Writes what is remembered for `path` now.
pub fn write(path: &Path) -> std::io::Result<()> {
    let text = {
        let g = LATEST.lock().unwrap_or_else(|e| e.into_inner());
        g.as_ref().and_then(|m| m.get(path).cloned())
    };
    let Some(text) = text else { return Ok(()) };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    write_atomic(path, text.as_bytes(), AtomicOptions::default())
}

/// Installs (once) a panic hook that writes every remembered document before the default hook
/// reports the panic.
pub fn install_panic_hook() {
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            // try_lock: a panic while the lock is held must not deadlock the hook.
            if let Ok(g) = LATEST.try_lock()
                && let Some(m) = g.as_ref()
            {
                for (path, text) in m {
                    if let Some(dir) = path.parent() {
                        let _ = std::fs::create_dir_all(dir);
                    }
                    let _ = write_atomic(path, text.as_bytes(), AtomicOptions::default());
                }
            }
            previous(info);
        }));
    });
}

/// A recovery file left by an earlier session, if any.
pub fn pending(path: &Path) -> Option<String> {
    // Far above any stage's script (4 MiB loads), so that no real recovery is ever dropped; the
    // cap only keeps a file that does not end from filling memory.
    let bytes = crate::capped_read::read_capped(path, 64 << 20, "a recovery file").ok()?;
    String::from_utf8(bytes).ok().filter(|t| !t.trim().is_empty())
}
