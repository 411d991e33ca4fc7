//! The recent-files list, kept between sessions in `recent.txt` in the user's config folder
//! (`$XDG_CONFIG_HOME/caldera` or `~/.config/caldera`), one path per line, newest first.

use std::path::{Path, PathBuf};

use crate::atomic_file::{AtomicOptions, write_atomic};

/// Most entries kept.
pub const MAX: usize = 8;

pub fn default_file() -> Option<PathBuf> {
    let base = std::env::var_os("XDG_CONFIG_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config")))?;
    Some(base.join("caldera").join("recent.txt"))
}

/// The list in `file` (missing or unreadable: empty), existing files only.
pub fn load(file: &Path) -> Vec<PathBuf> {
    crate::capped_read::read_capped(file, 1 << 20, "the recent-files list")
        .ok()
        .and_then(|b| String::from_utf8(b).ok())
        .map(|t| {
            t.lines().filter(|l| !l.trim().is_empty()).map(PathBuf::from).filter(|p| p.is_file()).take(MAX).collect()
        })
        .unwrap_or_default()
}

/// Writes the list; a failure only loses the list, never work, so it is reported, not raised.
pub fn store(file: &Path, list: &[PathBuf]) -> std::io::Result<()> {
    if let Some(dir) = file.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let text: String = list.iter().map(|p| format!("{}\n", p.display())).collect();
    write_atomic(file, text.as_bytes(), AtomicOptions::default())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_list_survives_a_round_trip_and_drops_missing_files() {
        let dir = std::env::temp_dir().join(format!("caldera-recent-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let a = dir.join("a.rhai");
        std::fs::write(&a, "x").unwrap();
        let file = dir.join("cfg/recent.txt");
        store(&file, &[a.clone(), dir.join("gone.rhai")]).unwrap();
        assert_eq!(load(&file), vec![a]);
        assert!(load(&dir.join("none.txt")).is_empty());
    }
}
