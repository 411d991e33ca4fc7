//! The stage editor (eframe/egui): `document` (the authored stage, undo, files), `runtime` (the
//! simulation and renderer running on it), `recovery` (autosave and the panic hook), and `app`
//! (the window: tool bar, palette, canvas, inspector, status and profiler). The library's other
//! modules know nothing of it.

pub mod app;
pub mod document;
pub mod recent;
pub mod recovery;
pub mod runtime;

pub use app::{EditorApp, Selection, Tool};

/// Opens the editor window on `stage` (or a new stage), the simulation running if asked, and
/// returns when the window closes.
pub fn run(stage: Option<std::path::PathBuf>, running: bool) -> Result<(), String> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_inner_size([1280.0, 800.0]).with_title("caldera"),
        ..Default::default()
    };
    eframe::run_native(
        "caldera",
        options,
        Box::new(move |cc| {
            cc.egui_ctx.set_theme(egui::Theme::Dark);
            let mut app =
                EditorApp::new(stage.as_deref(), recovery::default_path()).with_recent_file(recent::default_file());
            if running {
                app.toggle_run();
            }
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| format!("cannot open the editor window: {e}"))
}
