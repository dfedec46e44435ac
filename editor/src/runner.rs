//! Runs the engine in a background thread: progress and the result come back over a
//! channel, and a flag cancels the run. The editor computes nothing itself.

use servoscope_analysis::experiment::run_compiled;
use servoscope_analysis::io::Table;
use servoscope_engine::compile::compile;
use servoscope_engine::diagram::Diagram;
use servoscope_engine::expr::Scope;
use servoscope_engine::{simulate, Inputs, Registry, RunSpec, Trace};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, TryRecvError};
use std::sync::Arc;

/// What to run: a snapshot of the diagram and, optionally, measured data that drives
/// the inports and sets the output times.
#[derive(Clone)]
pub struct RunRequest {
    pub label: String,
    pub diagram: Diagram,
    pub path: Option<PathBuf>,
    /// The diagram is what the file holds (messages may then cite its lines).
    pub saved: bool,
    pub table: Option<Arc<Table>>,
    pub probes: Vec<String>,
}

/// Messages from the run thread.
enum Msg {
    Progress(f64),
    Done(Result<Trace, String>),
}

/// A run in progress.
pub struct Runner {
    pub label: String,
    /// Whether the run was driven by measured data (its trace is then comparable).
    pub on_data: bool,
    pub progress: f64,
    rx: Receiver<Msg>,
    cancel: Arc<AtomicBool>,
}

/// One step of a run's life seen by [`Runner::poll`].
pub enum Poll {
    Running,
    Finished(Result<Trace, String>),
}

impl Runner {
    /// Starts `req` on a new thread; `wake` is called when there is news (a repaint).
    pub fn start(req: RunRequest, registry: Registry, wake: impl Fn() + Send + 'static) -> Runner {
        let (tx, rx) = channel();
        let cancel = Arc::new(AtomicBool::new(false));
        let stop = cancel.clone();
        let on_data = req.table.is_some();
        let label = req.label.clone();
        std::thread::spawn(move || {
            let tx2 = tx.clone();
            let mut last = -1.0;
            let mut progress = |f: f64| {
                if f - last >= 0.01 {
                    last = f;
                    let _ = tx2.send(Msg::Progress(f));
                    wake();
                }
                !stop.load(Ordering::Relaxed)
            };
            let result = run(&req, &registry, &mut progress);
            let _ = tx.send(Msg::Done(result));
        });
        Runner {
            label,
            on_data,
            progress: 0.0,
            rx,
            cancel,
        }
    }

    /// Asks the run to stop at its next progress report.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// Takes the news from the thread.
    pub fn poll(&mut self) -> Poll {
        loop {
            match self.rx.try_recv() {
                Ok(Msg::Progress(f)) => self.progress = f,
                Ok(Msg::Done(r)) => return Poll::Finished(r),
                Err(TryRecvError::Empty) => return Poll::Running,
                Err(TryRecvError::Disconnected) => {
                    return Poll::Finished(Err("the run stopped unexpectedly".into()))
                }
            }
        }
    }
}

/// Compiles and simulates (on the data's time stamps when there is data).
fn run(
    req: &RunRequest,
    registry: &Registry,
    progress: &mut dyn FnMut(f64) -> bool,
) -> Result<Trace, String> {
    let source = crate::ports::source(req.path.as_deref(), req.saved);
    let mut compiled =
        compile(&req.diagram, registry, &source, &Scope::new()).map_err(|e| e.to_string())?;
    let sim = &req.diagram.simulation;
    let result = match &req.table {
        Some(table) => run_compiled(&mut compiled, table, sim, &req.probes, progress),
        None => {
            let mut inputs = Inputs::none(&compiled);
            let spec = RunSpec {
                t_start: 0.0,
                t_end: sim.t_end,
                output_times: None,
                breakpoints: Vec::new(),
                probes: req.probes.clone(),
            };
            simulate(&mut compiled, sim, &mut inputs, &spec, progress)
        }
    };
    result.map_err(|e| e.to_string())
}

/// Runs synchronously (tests and command-line use).
pub fn run_blocking(req: &RunRequest, registry: &Registry) -> Result<Trace, String> {
    run(req, registry, &mut |_| true)
}

#[cfg(test)]
mod tests {
    use super::*;
    use servoscope_engine::load::parse_diagram;

    const STEP: &str = r#"Model(
        blocks: {"s": (kind: "step", params: {"t0": 0.1})},
        outports: [(name: "y", from: "s.y")],
        simulation: (t_end: 0.2, output_dt: 0.01),
    )"#;

    fn request() -> RunRequest {
        RunRequest {
            label: "run 1".into(),
            diagram: parse_diagram(STEP, "step.ron").unwrap(),
            path: None,
            saved: false,
            table: None,
            probes: Vec::new(),
        }
    }

    #[test]
    fn background_run_returns_the_trace() {
        let mut r = Runner::start(request(), servoscope_blocks::registry(), || {});
        let trace = loop {
            if let Poll::Finished(t) = r.poll() {
                break t.unwrap();
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        };
        assert_eq!(trace.names, ["y"]);
        assert_eq!(*trace.values[0].last().unwrap(), 1.0);
    }

    #[test]
    fn compile_errors_come_back_as_one_line() {
        let mut req = request();
        req.diagram.outports[0].from = "s.nope".into();
        let e = run_blocking(&req, &servoscope_blocks::registry()).unwrap_err();
        assert!(e.contains("nope") && !e.contains('\n'), "{e}");
    }
}
