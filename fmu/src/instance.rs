//! One FMU instance, whatever the FMI version: the model loaded from the FMU's
//! `resources/`, its variables, the parameters and inputs set through FMI, and once
//! initialised the co-simulation that `doStep` advances. Every failure is a one-line
//! message, the same the command line prints.

use crate::description::{instantiation_token, FmiVersion};
use crate::variables::{Role, Variables};
use servoscope_engine::diagram::Simulation;
use servoscope_engine::expr::Scope;
use servoscope_engine::{CoSimulation, Compiled, Error, Model};
use std::path::Path;

/// The model file inside `resources/`.
pub const MODEL_FILE: &str = "model.ron";

/// Status of an FMI call (the same first five values in FMI 2 and 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(C)]
pub enum Status {
    Ok = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
}

/// Where messages go: (status, category, message).
pub type Logger = Box<dyn Fn(Status, &str, &str)>;

/// The FMI state machine, as far as co-simulation needs it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    Instantiated,
    Initialization,
    Step,
    Terminated,
    /// The simulation failed: only reset and free are allowed.
    Failed,
}

pub type CallResult = Result<(), String>;

pub struct Instance {
    logger: Logger,
    pub logging_on: bool,
    model: Model,
    vars: Variables,
    /// Parameters set through FMI (SI); the others keep their model values.
    overrides: Scope,
    /// Every parameter's value with the overrides applied (SI).
    values: Scope,
    inputs: Vec<f64>,
    sim: Simulation,
    start_time: f64,
    mode: Mode,
    /// Built when first needed, rebuilt when parameters or inputs changed before the
    /// simulation started.
    cosim: Option<CoSimulation>,
    stale: bool,
}

impl Instance {
    /// Loads the model of the FMU whose resources are in `resources` and checks that it
    /// is the model the description was written for.
    pub fn new(
        version: FmiVersion,
        resources: &Path,
        token: &str,
        logger: Logger,
        logging_on: bool,
    ) -> Result<Instance, (Logger, String)> {
        let (model, vars, inputs, values) = match Self::load(version, resources, token) {
            Ok(loaded) => loaded,
            Err(e) => return Err((logger, e)),
        };
        Ok(Instance {
            logger,
            logging_on,
            sim: model.diagram.simulation.clone(),
            model,
            vars,
            overrides: Scope::new(),
            values,
            inputs,
            start_time: 0.0,
            mode: Mode::Instantiated,
            cosim: None,
            stale: true,
        })
    }

    /// The model, its variables, its inputs' defaults and its parameter values.
    fn load(
        version: FmiVersion,
        resources: &Path,
        token: &str,
    ) -> Result<(Model, Variables, Vec<f64>, Scope), String> {
        let path = resources.join(MODEL_FILE);
        let text = std::fs::read_to_string(&path)
            .map_err(|e| format!("{}: cannot read the FMU's model: {e}", path.display()))?;
        let expected = instantiation_token(version, &text);
        if token != expected {
            return Err(format!(
                "instantiation token {token} does not match this FMU's model ({expected}): \
                 the modelDescription.xml and resources/{MODEL_FILE} come from different exports"
            ));
        }
        let model = Model::from_text(&text, &path.display().to_string()).map_err(str_err)?;
        let compiled = compile(&model, &Scope::new())?;
        let vars = Variables::of(&model, &compiled).map_err(str_err)?;
        let inputs = compiled.inputs().iter().map(|i| i.default).collect();
        let values = model.parameters(&Scope::new()).map_err(str_err)?;
        Ok((model, vars, inputs, values))
    }

    pub fn log(&self, status: Status, message: &str) {
        if status == Status::Ok && !self.logging_on {
            return;
        }
        let category = match status {
            Status::Ok => "logEvents",
            Status::Warning => "logStatusWarning",
            Status::Discard => "logStatusDiscard",
            Status::Error => "logStatusError",
            Status::Fatal => "logStatusFatal",
        };
        (self.logger)(status, category, message);
    }

    pub fn enter_initialization(&mut self, tolerance: Option<f64>, start: f64) -> CallResult {
        self.expect(&[Mode::Instantiated], "enter initialization mode")?;
        if let Some(tol) = tolerance {
            if !(tol.is_finite() && tol > 0.0) {
                return Err(format!("tolerance must be a positive number, got {tol}"));
            }
            self.sim.rtol = tol;
        }
        if !start.is_finite() {
            return Err(format!("start time must be finite, got {start}"));
        }
        self.start_time = start;
        self.stale = true;
        self.mode = Mode::Initialization;
        Ok(())
    }

    /// FMI 2 sets the experiment before initialization: the same settings.
    pub fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64) -> CallResult {
        self.expect(&[Mode::Instantiated], "set up the experiment")?;
        self.enter_initialization(tolerance, start)?;
        self.mode = Mode::Instantiated;
        Ok(())
    }

    /// FMI 2 enters initialization without settings (set up before).
    pub fn enter_initialization_as_set_up(&mut self) -> CallResult {
        self.expect(&[Mode::Instantiated], "enter initialization mode")?;
        self.mode = Mode::Initialization;
        Ok(())
    }

    pub fn exit_initialization(&mut self) -> CallResult {
        self.expect(&[Mode::Initialization], "exit initialization mode")?;
        self.ready()?;
        self.mode = Mode::Step;
        Ok(())
    }

    pub fn terminate(&mut self) -> CallResult {
        self.expect(&[Mode::Step, Mode::Initialization], "terminate")?;
        self.mode = Mode::Terminated;
        Ok(())
    }

    /// Back to the state after instantiation: model parameters and inputs restored.
    pub fn reset(&mut self) -> CallResult {
        self.overrides.clear();
        self.values = self.model.parameters(&Scope::new()).map_err(str_err)?;
        self.inputs = self
            .vars
            .list
            .iter()
            .filter(|v| matches!(v.role, Role::Input(_)))
            .map(|v| v.start.unwrap_or(0.0))
            .collect();
        self.sim = self.model.diagram.simulation.clone();
        self.start_time = 0.0;
        self.cosim = None;
        self.stale = true;
        self.mode = Mode::Instantiated;
        Ok(())
    }

    pub fn get(&mut self, vr: u32) -> Result<f64, String> {
        self.expect(
            &[
                Mode::Instantiated,
                Mode::Initialization,
                Mode::Step,
                Mode::Terminated,
            ],
            "get a value",
        )?;
        let role = self.variable(vr)?.role.clone();
        Ok(match role {
            Role::Time => self
                .cosim
                .as_ref()
                .map_or(self.start_time, CoSimulation::time),
            Role::Input(k) => self.inputs[k],
            Role::Parameter(name) => self.values[&name],
            Role::Output(k) => self.ready()?.output(k).map_err(str_err)?,
        })
    }

    pub fn set(&mut self, vr: u32, value: f64) -> CallResult {
        self.expect(
            &[Mode::Instantiated, Mode::Initialization, Mode::Step],
            "set a value",
        )?;
        let v = self.variable(vr)?.clone();
        if !value.is_finite() {
            return Err(format!("{} = {value}: not a finite number", v.name));
        }
        match v.role {
            Role::Time | Role::Output(_) => Err(format!(
                "'{}' is {}: it cannot be set",
                v.name,
                if v.role == Role::Time {
                    "the time"
                } else {
                    "an output"
                }
            )),
            Role::Input(k) => {
                self.inputs[k] = value;
                match (&mut self.cosim, self.mode) {
                    (Some(c), Mode::Step) => c.set_input(k, value),
                    _ => self.stale = true,
                }
                Ok(())
            }
            Role::Parameter(name) => {
                if let (Some(lo), Some(hi)) = (v.min, v.max) {
                    if !(lo..=hi).contains(&value) {
                        return Err(format!(
                            "{name} = {value} {}: outside its bounds [{lo}, {hi}]",
                            v.unit
                        ));
                    }
                }
                let mut overrides = self.overrides.clone();
                overrides.insert(name, value);
                let values = self.model.parameters(&overrides).map_err(str_err)?;
                if self.mode == Mode::Step {
                    let compiled = compile(&self.model, &overrides)?;
                    if let Some(c) = &mut self.cosim {
                        c.retune(compiled).map_err(str_err)?;
                    }
                } else {
                    self.stale = true;
                }
                self.overrides = overrides;
                self.values = values;
                Ok(())
            }
        }
    }

    pub fn do_step(&mut self, t: f64, h: f64) -> CallResult {
        self.expect(&[Mode::Step], "do a step")?;
        if !(h.is_finite() && h >= 0.0) {
            return Err(format!(
                "communication step size must be a non-negative number, got {h}"
            ));
        }
        let c = self.cosim.as_mut().ok_or("not initialised")?;
        let now = c.time();
        if (t - now).abs() > 1e-9 * now.abs().max(1.0) {
            return Err(format!(
                "doStep from t = {t} s, but the FMU is at t = {now} s (communication points \
                 must follow each other)"
            ));
        }
        match c.advance(now + h) {
            Ok(()) => Ok(()),
            Err(e) => {
                self.mode = Mode::Failed;
                Err(e.to_string())
            }
        }
    }

    /// The co-simulation with the current parameters and inputs (built if needed).
    fn ready(&mut self) -> Result<&mut CoSimulation, String> {
        if self.stale || self.cosim.is_none() {
            let compiled = compile(&self.model, &self.overrides)?;
            let mut c = CoSimulation::new(compiled, &self.sim, self.start_time).map_err(str_err)?;
            for (k, v) in self.inputs.iter().enumerate() {
                c.set_input(k, *v);
            }
            c.start().map_err(str_err)?;
            self.cosim = Some(c);
            self.stale = false;
        }
        Ok(self.cosim.as_mut().expect("built above"))
    }

    fn variable(&self, vr: u32) -> Result<&crate::variables::Variable, String> {
        self.vars.get(vr).ok_or_else(|| {
            format!(
                "no variable with value reference {vr} (this FMU has 0 to {})",
                self.vars.list.len() - 1
            )
        })
    }

    fn expect(&self, allowed: &[Mode], what: &str) -> CallResult {
        if allowed.contains(&self.mode) {
            Ok(())
        } else {
            Err(format!("cannot {what} in {:?} mode", self.mode))
        }
    }

    /// Marks the instance failed after a panic (a bug) was caught at the boundary.
    pub fn fail(&mut self) {
        self.mode = Mode::Failed;
    }
}

fn compile(model: &Model, overrides: &Scope) -> Result<Compiled, String> {
    model
        .compile(&servoscope_blocks::registry(), overrides)
        .map_err(str_err)
}

fn str_err(e: Error) -> String {
    e.to_string().replace('\n', " ")
}
