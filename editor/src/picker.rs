//! The system's Open / Save as dialogs (rfd: the XDG desktop portal, else zenity, on
//! Linux; the native panels on Windows and macOS). A dialog runs on a worker thread and
//! the UI polls for its answer, so the window keeps drawing meanwhile.

use std::future::Future;
use std::path::{Path, PathBuf};
use std::pin::Pin;
use std::sync::mpsc::{self, Receiver, TryRecvError};
use std::time::{Duration, Instant};

type Answer = Pin<Box<dyn Future<Output = Option<rfd::FileHandle>> + Send>>;

/// What a file is asked for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Purpose {
    Open,
    SaveAs,
}

/// A dialog that answers with nothing sooner than this never showed: the system has
/// no file dialog (no desktop portal, no zenity).
const NO_DIALOG: Duration = Duration::from_millis(700);

/// A system dialog on its way: what it is for, when it started, its answer.
struct Pending {
    purpose: Purpose,
    started: Instant,
    rx: Receiver<Option<PathBuf>>,
}

/// At most one system file dialog in progress.
#[derive(Default)]
pub struct Picker {
    pending: Option<Pending>,
}

impl Picker {
    pub fn is_pending(&self) -> bool {
        self.pending.is_some()
    }

    /// Shows a dialog starting in `dir`, proposing `file_name` to save as.
    pub fn start(
        &mut self,
        purpose: Purpose,
        dir: Option<&Path>,
        file_name: Option<&str>,
        ctx: &egui::Context,
    ) {
        let mut dialog = rfd::AsyncFileDialog::new().add_filter("Servoscope model", &["ron"]);
        if let Some(d) = dir {
            dialog = dialog.set_directory(d);
        }
        let answer: Answer = match purpose {
            Purpose::Open => Box::pin(dialog.set_title("Open model").pick_file()),
            Purpose::SaveAs => {
                let name = file_name.map(with_extension).unwrap_or_default();
                let dialog = dialog.set_title("Save model as").set_file_name(name);
                Box::pin(dialog.save_file())
            }
        };
        let (tx, rx) = mpsc::channel();
        let ctx = ctx.clone();
        std::thread::spawn(move || {
            let path = pollster::block_on(answer).map(|f| f.path().to_path_buf());
            let _ = tx.send(path);
            ctx.request_repaint();
        });
        self.pending = Some(Pending {
            purpose,
            started: Instant::now(),
            rx,
        });
    }

    /// The answer once the dialog has closed: the chosen file, or `None` when cancelled
    /// (a file to save gets the `.ron` extension if it has none), and whether "no file"
    /// came too fast for any dialog to have been shown.
    pub fn poll(&mut self) -> Option<(Purpose, Option<PathBuf>, bool)> {
        let p = self.pending.as_ref()?;
        let answer = match p.rx.try_recv() {
            Ok(path) => path,
            Err(TryRecvError::Empty) => return None,
            Err(TryRecvError::Disconnected) => None,
        };
        let (purpose, at_once) = (p.purpose, p.started.elapsed() < NO_DIALOG);
        self.pending = None;
        let answer = match purpose {
            Purpose::SaveAs => answer.map(|p| p.with_extension(ext_or_ron(&p))),
            Purpose::Open => answer,
        };
        let none_at_once = answer.is_none() && at_once;
        Some((purpose, answer, none_at_once))
    }
}

/// `name` with `.ron` unless it has an extension.
fn with_extension(name: &str) -> String {
    let p = Path::new(name);
    p.with_extension(ext_or_ron(p)).display().to_string()
}

fn ext_or_ron(p: &Path) -> String {
    p.extension()
        .map(|e| e.to_string_lossy().to_string())
        .unwrap_or_else(|| "ron".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saved_files_get_the_model_extension() {
        assert_eq!(with_extension("valve"), "valve.ron");
        assert_eq!(with_extension("valve.ron"), "valve.ron");
        assert_eq!(with_extension("bench.txt"), "bench.txt");
    }
}
