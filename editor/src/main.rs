//! `servoscope-editor [MODEL.ron] [--csv DATA.csv] [--run] [--diagnose]`: the desktop
//! editor (arguments act in order: `--diagnose` diagnoses the model on the data loaded).
//! Environment: `SERVOSCOPE_CONFIG_DIR` (recent files, recovery), `SERVOSCOPE_MODELS`
//! (reference models), `SERVOSCOPE_AUTOSAVE_SECS` (default 2), `SERVOSCOPE_NATIVE_DIALOGS=0`
//! (the in-app path dialogs instead of the system file dialogs).

use servoscope_editor::{files, App, Command};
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
    app.set_native_dialogs(std::env::var("SERVOSCOPE_NATIVE_DIALOGS").map_or(true, |v| v != "0"));
    let autosave = std::env::var("SERVOSCOPE_AUTOSAVE_SECS").ok();
    if let Some(secs) = autosave.and_then(|s| s.parse::<u64>().ok()) {
        app.set_autosave_interval(std::time::Duration::from_secs(secs.max(1)));
    }
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--run" => app.send(Command::Run),
            "--diagnose" => {
                app.send(Command::ShowPage(servoscope_editor::app::Page::Diagnose));
                app.send(Command::RunDiagnosis);
            }
            "--csv" => {
                if let Some(p) = args.next() {
                    app.send(Command::LoadCsv(PathBuf::from(p)));
                }
            }
            path => app.send(Command::Open(PathBuf::from(path))),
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
        Box::new(move |_cc| Ok(Box::new(Window(app)))),
    )
}
