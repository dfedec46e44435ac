//! Runs the engine in a background thread: progress and the result come back over a
//! channel, and a flag cancels the run. The editor computes nothing itself.

use servoscope_analysis::experiment::run_compiled;
use servoscope_analysis::io::Table;
use servoscope_engine::compile::compile;
use servoscope_engine::diagram::Diagram;
use servoscope_engine::expr::Scope;
use servoscope_engine::simulate::Series;
use servoscope_engine::Compiled;
use servoscope_engine::{simulate, Inputs, Registry, RunSpec, Trace};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, TryRecvError};
use std::sync::Arc;

/// What drives the inports of a run without measured data.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum NoData {
    /// Every inport holds its default value.
    #[default]
    Defaults,
    /// Every inport steps from its default by `by` (SI) at time `at` [s].
    Step { by: f64, at: f64 },
}

impl NoData {
    /// What a run without data does to the inports of `d`, in words ("" without any).
    pub fn describe(self, d: &Diagram) -> String {
        let each = d.inports.iter().map(|i| {
            let unit = i.quantity.si_unit();
            match self {
                NoData::Defaults => format!("{} held at {} {unit}", i.name, i.default),
                NoData::Step { by, at } => {
                    format!(
                        "{} steps {} → {} {unit} at {at} s",
                        i.name,
                        i.default,
                        i.default + by
                    )
                }
            }
        });
        let all: Vec<String> = each.collect();
        if all.is_empty() {
            String::new()
        } else {
            format!("no data: {}", all.join(", "))
        }
    }

    /// The inputs of `model` over `[0, t_end]` and their breakpoints.
    fn inputs(self, model: &Compiled, t_end: f64) -> (Inputs, Vec<f64>) {
        let NoData::Step { by, at } = self else {
            return (Inputs::none(model), Vec::new());
        };
        // A step as a ramp over a millionth of the run (a series has no jumps).
        let rise = 1e-6 * t_end.max(at).max(1e-9);
        let t = vec![0.0, at, at + rise, (at + rise).max(t_end) + rise];
        let series = model
            .inputs()
            .iter()
            .map(|i| {
                let (a, b) = (i.default, i.default + by);
                Some(Series::new(t.clone(), vec![a, a, b, b]))
            })
            .collect();
        (Inputs { series }, vec![at, at + rise])
    }
}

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
    /// Parameter values (SI) that belong to the table's experiment.
    pub overrides: Scope,
    /// What drives the inports when there is no table.
    pub no_data: NoData,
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
        compile(&req.diagram, registry, &source, &req.overrides).map_err(|e| e.to_string())?;
    let sim = &req.diagram.simulation;
    let result = match &req.table {
        Some(table) => run_compiled(&mut compiled, table, sim, &req.probes, progress),
        None => {
            let (mut inputs, breakpoints) = req.no_data.inputs(&compiled, sim.t_end);
            let spec = RunSpec {
                t_start: 0.0,
                t_end: sim.t_end,
                output_times: None,
                breakpoints,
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
            overrides: Scope::new(),
            no_data: NoData::Defaults,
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
    fn without_data_inports_hold_their_default_or_step() {
        let text = r#"Model(
            inports: [(name: "u", quantity: position, default: 0.5)],
            outports: [(name: "y", from: "u")],
            simulation: (t_end: 1.0, output_dt: 0.01),
        )"#;
        let mut req = request();
        req.diagram = parse_diagram(text, "u.ron").unwrap();
        let reg = servoscope_blocks::registry();
        let y = |req: &RunRequest, t: f64| {
            let trace = run_blocking(req, &reg).unwrap();
            let k = trace.time.iter().position(|&x| x >= t).unwrap();
            trace.values[0][k]
        };
        assert_eq!(y(&req, 0.9), 0.5);
        assert_eq!(
            req.no_data.describe(&req.diagram),
            "no data: u held at 0.5 m"
        );
        req.no_data = NoData::Step { by: 0.25, at: 0.3 };
        assert_eq!((y(&req, 0.2), y(&req, 0.5)), (0.5, 0.75));
        assert_eq!(
            req.no_data.describe(&req.diagram),
            "no data: u steps 0.5 → 0.75 m at 0.3 s"
        );
    }

    #[test]
    fn compile_errors_come_back_as_one_line() {
        let mut req = request();
        req.diagram.outports[0].from = "s.nope".into();
        let e = run_blocking(&req, &servoscope_blocks::registry()).unwrap_err();
        assert!(e.contains("nope") && !e.contains('\n'), "{e}");
    }
}
