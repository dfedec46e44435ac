//! `servoscope-editor [MODEL.ron] [--csv DATA.csv] [--run]`: the desktop editor.
//! Environment: `SERVOSCOPE_CONFIG_DIR` (recent files, recovery), `SERVOSCOPE_MODELS`
//! (reference models), `SERVOSCOPE_AUTOSAVE_SECS` (default 30), `SERVOSCOPE_NATIVE_DIALOGS=0`
//! (the in-app path dialogs instead of the system file dialogs).

use servoscope_editor::{files, App};
use std::path::PathBuf;

struct Window(App);

impl eframe::App for Window {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.0.ui(ui);
    }
    fn on_exit(&mut self, _gl: Option<&eframe::glow::Context>) {
        self.0.on_exit();
    }
}

fn main() -> eframe::Result {
    let mut app = App::new(servoscope_blocks::registry(), files::config_dir());
    app.native_dialogs = std::env::var("SERVOSCOPE_NATIVE_DIALOGS").map_or(true, |v| v != "0");
    let autosave = std::env::var("SERVOSCOPE_AUTOSAVE_SECS").ok();
    if let Some(secs) = autosave.and_then(|s| s.parse::<u64>().ok()) {
        app.set_autosave_interval(std::time::Duration::from_secs(secs.max(1)));
    }
    let mut args = std::env::args().skip(1);
    let mut run = false;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--run" => run = true,
            "--csv" => {
                if let Some(p) = args.next() {
                    app.measure_dialog.path = p;
                    app.measure_dialog.read_columns();
                    app.load_measurement();
                }
            }
            path => app.open_path(&PathBuf::from(path)),
        }
    }
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("Servoscope")
            .with_inner_size([1400.0, 900.0]),
        ..Default::default()
    };
    eframe::run_native(
        "Servoscope",
        options,
        Box::new(move |cc| {
            if run {
                app.start_run(&cc.egui_ctx);
            }
            Ok(Box::new(Window(app)))
        }),
    )
}
