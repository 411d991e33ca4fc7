//! The document being edited: the authored stage, where it lives on disk, whether it differs
//! from what was saved, and the undo and redo stacks. Every edit goes through [`Document::edit`],
//! one undo step each (a whole brush stroke is one edit). Knows nothing of egui or the running
//! simulation, which never changes the document.

use std::cell::Cell;
use std::path::{Path, PathBuf};

use crate::stage::{self, Stage, StageError};

/// Undo steps kept (at least 100, as designers expect).
pub const UNDO_LIMIT: usize = 256;

pub struct Document {
    pub stage: Stage,
    pub path: Option<PathBuf>,
    /// The script text of the last save or load (`None`: never saved).
    saved: Option<String>,
    undo: Vec<(String, Stage)>,
    redo: Vec<(String, Stage)>,
    /// Bumped on every change of `stage`, so that views know when to rebuild.
    pub revision: u64,
    /// `dirty()` at a revision: the answer generates the whole script, and the window asks
    /// several times a frame.
    dirty_at: Cell<Option<(u64, bool)>>,
}

impl Document {
    pub fn new(stage: Stage) -> Self {
        Document {
            stage,
            path: None,
            saved: None,
            undo: Vec::new(),
            redo: Vec::new(),
            revision: 0,
            dirty_at: Cell::new(None),
        }
    }

    pub fn open(path: &Path) -> Result<Self, StageError> {
        let stage = stage::load(path)?;
        let saved = stage::to_script(&stage).ok();
        Ok(Document { path: Some(path.to_path_buf()), saved, ..Document::new(stage) })
    }

    /// Whether the stage differs from the file (a new stage is dirty once edited).
    pub fn dirty(&self) -> bool {
        if let Some((rev, d)) = self.dirty_at.get()
            && rev == self.revision
        {
            return d;
        }
        let d = match (&self.saved, stage::to_script(&self.stage)) {
            (Some(s), Ok(now)) => *s != now,
            (None, _) => self.revision > 0,
            (Some(_), Err(_)) => true,
        };
        self.dirty_at.set(Some((self.revision, d)));
        d
    }

    /// Applies `f` to the stage as one undoable step named `what`.
    pub fn edit(&mut self, what: &str, f: impl FnOnce(&mut Stage)) {
        let before = self.stage.clone();
        f(&mut self.stage);
        if self.stage == before {
            return;
        }
        self.undo.push((what.to_string(), before));
        if self.undo.len() > UNDO_LIMIT {
            self.undo.remove(0);
        }
        self.redo.clear();
        self.revision += 1;
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    /// What the next undo would take back.
    pub fn undo_name(&self) -> Option<&str> {
        self.undo.last().map(|(w, _)| w.as_str())
    }

    pub fn redo_name(&self) -> Option<&str> {
        self.redo.last().map(|(w, _)| w.as_str())
    }

    pub fn undo(&mut self) -> bool {
        self.travel(false)
    }

    pub fn redo(&mut self) -> bool {
        self.travel(true)
    }

    /// One step back (or forward): the stage from the top of one history replaces the current
    /// one, which goes on top of the other history under the same name.
    fn travel(&mut self, forward: bool) -> bool {
        let (from, to) = if forward { (&mut self.redo, &mut self.undo) } else { (&mut self.undo, &mut self.redo) };
        let Some((what, stage)) = from.pop() else { return false };
        let now = std::mem::replace(&mut self.stage, stage);
        to.push((what, now));
        self.revision += 1;
        true
    }

    /// Saves to `path` (atomically, keeping a backup) and makes it the document's file.
    pub fn save_to(&mut self, path: &Path) -> Result<(), StageError> {
        stage::save(&self.stage, path)?;
        self.saved = stage::to_script(&self.stage).ok();
        self.dirty_at.set(None);
        self.path = Some(path.to_path_buf());
        Ok(())
    }

    /// The file name for the title bar.
    pub fn title(&self) -> String {
        let name = self
            .path
            .as_ref()
            .and_then(|p| p.file_name())
            .map_or("untitled".into(), |n| n.to_string_lossy().into_owned());
        format!("{}{name} — caldera", if self.dirty() { "● " } else { "" })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undo_and_redo_walk_the_history_and_an_edit_drops_the_redo() {
        let mut d = Document::new(Stage::new("t"));
        assert!(!d.dirty());
        d.edit("rename", |s| s.name = "a".into());
        d.edit("rename", |s| s.name = "b".into());
        assert!(d.dirty());
        assert!(d.undo());
        assert_eq!(d.stage.name, "a");
        assert!(d.redo());
        assert_eq!(d.stage.name, "b");
        d.undo();
        d.edit("rename", |s| s.name = "c".into());
        assert!(!d.can_redo());
        // An edit that changes nothing is no step.
        let n = d.undo.len();
        d.edit("nothing", |_| {});
        assert_eq!(d.undo.len(), n);
        for k in 0..150 {
            d.edit("n", |s| s.width = 16 + k);
        }
        let mut steps = 0;
        while d.undo() {
            steps += 1;
        }
        assert!(steps >= 100, "{steps} undo steps");
    }
}
