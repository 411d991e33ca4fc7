//! The templates a stage refers to by name, loaded on first use from a list of folders and
//! kept: `NAME` is `NAME.svg` in the first folder that has it. Names are checked by the loader
//! (a-z, 0-9, - and _ only), so a name can never leave its folder.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::stage::StageError;
use crate::template::Template;

#[derive(Debug, Default)]
pub struct TemplateLibrary {
    dirs: Vec<PathBuf>,
    cache: HashMap<String, Template>,
}

impl TemplateLibrary {
    pub fn new(dirs: Vec<PathBuf>) -> Self {
        TemplateLibrary { dirs, cache: HashMap::new() }
    }

    /// The folders a stage's templates are looked for in: `templates/` beside the stage file and
    /// one level up (a `levels/` folder next to `templates/`), then in the working directory,
    /// then the crate's own.
    pub fn for_stage(stage_file: Option<&Path>) -> Self {
        let mut dirs = Vec::new();
        if let Some(dir) = stage_file.and_then(Path::parent) {
            let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
            dirs.push(dir.join("templates"));
            dirs.push(dir.join("..").join("templates"));
        }
        dirs.push(PathBuf::from("templates"));
        dirs.push(Path::new(env!("CARGO_MANIFEST_DIR")).join("templates"));
        TemplateLibrary::new(dirs)
    }

    /// The template `name`, loading it if needed.
    pub fn get(&mut self, name: &str) -> Result<&Template, StageError> {
        if !self.cache.contains_key(name) {
            let file = format!("{name}.svg");
            let Some(path) = self.dirs.iter().map(|d| d.join(&file)).find(|p| p.is_file()) else {
                let looked: Vec<String> = self.dirs.iter().map(|d| d.display().to_string()).collect();
                return Err(StageError::Build {
                    stage: String::new(),
                    message: format!("no template '{name}' ({file} not found in {})", looked.join(", ")),
                });
            };
            let t = Template::load(&path)?;
            self.cache.insert(name.to_string(), t);
        }
        self.cache
            .get(name)
            .ok_or_else(|| StageError::Build { stage: String::new(), message: format!("no template '{name}'") })
    }

    /// The names of every template the folders hold, sorted, without duplicates.
    pub fn available(&self) -> Vec<String> {
        let mut names: Vec<String> = self
            .dirs
            .iter()
            .filter_map(|d| std::fs::read_dir(d).ok())
            .flat_map(|rd| rd.filter_map(|e| e.ok()))
            .filter_map(|e| {
                let p = e.path();
                (p.extension().is_some_and(|x| x == "svg"))
                    .then(|| p.file_stem().map(|s| s.to_string_lossy().into_owned()))?
            })
            .collect();
        names.sort();
        names.dedup();
        names
    }

    /// The newest modification time of any template file in the folders (to notice edits).
    pub fn latest_change(&self) -> Option<std::time::SystemTime> {
        self.dirs
            .iter()
            .filter_map(|d| std::fs::read_dir(d).ok())
            .flat_map(|rd| rd.filter_map(|e| e.ok()))
            .filter(|e| e.path().extension().is_some_and(|x| x == "svg"))
            .filter_map(|e| e.metadata().and_then(|m| m.modified()).ok())
            .max()
    }

    /// Drops every loaded template, so the next use reads the files again (after an edit).
    pub fn reload(&mut self) {
        self.cache.clear();
    }
}
