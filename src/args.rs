//! Command-line arguments.

use crate::values::{self, Assignment};
use clap::{Args, Parser, Subcommand};
use servoscope_analysis::io::ColumnMap;
use servoscope_analysis::shard::Shard;
use servoscope_analysis::sweep::Dist;
use servoscope_engine::effect::Effect;
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "servoscope",
    version,
    about = "Block-diagram models of electrohydraulic actuators: simulate, compare with measurements, diagnose missing physics"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// The whole promise on a built-in example: a model, data with a hidden effect, the
    /// failure shown, the effect named and added, the error falling, a report.
    Demo {
        /// Folder for the data, models and report.
        #[arg(long, default_value = "servoscope-demo")]
        out: PathBuf,
    },
    /// Validate a model and print a summary (blocks, states, loops, rates).
    Check { model: PathBuf },
    /// Simulate a model, optionally driven by measured data.
    Run(RunArgs),
    /// Compare a model with measurements: errors per experiment and channel.
    Compare(CompareArgs),
    /// Audit measurements against the model before any tuning: time base, sensor
    /// quantisation, and the flow balance of shaft speed against rod velocity (add the
    /// speed column to a suite with --map omega=COLUMN:rpm).
    Audit(AuditArgs),
    /// Calibrate the uncertain parameters (those with bounds) on measurements, from one
    /// start or many; `fit MODEL --starts K --plan PLAN`, `fit run` and `fit merge` split
    /// the starts over a cluster.
    Fit(FitArgs),
    /// List the effect catalog.
    Effects,
    /// List the block kinds with their ports and parameters (units, defaults, meaning).
    Blocks {
        /// One kind only (e.g. cylinder).
        kind: Option<String>,
    },
    /// Sweep parameters over a grid or Monte Carlo samples: one row of metrics per run;
    /// `sweep run PLAN --shard I/N` and `sweep merge PLAN PARTS` split it over a cluster.
    Sweep(SweepArgs),
    /// Linearise a model at rest (or at given inputs) and print its Bode response.
    Bode(BodeArgs),
    /// ARX identification: fit y(k) from past outputs and inputs on one record,
    /// validate on another.
    Arx(ArxArgs),
    /// Find which physical effect the model is missing; `diagnose MODEL --plan PLAN`,
    /// `diagnose run PLAN --shard I/N` and `diagnose merge PLAN PARTS` split it over a cluster.
    Diagnose(DiagnoseArgs),
    /// Add an effect to a model and fit it: writes a new model.
    Apply(ApplyArgs),
    /// Write the model's evaluation as Rust source: a kernel that a Rust program
    /// (hardware-in-the-loop, the fastest runs) attaches to the compiled model.
    Codegen {
        model: PathBuf,
        /// The Rust file to write (an existing file only if it is a generated kernel).
        #[arg(long, short)]
        out: PathBuf,
    },
    /// Export a co-simulation FMU (FMI 3.0 or 2.0) that runs the model with its own solver.
    Fmu(FmuArgs),
}

#[derive(Args, Debug)]
pub struct FmuArgs {
    pub model: PathBuf,
    /// The FMU to write.
    #[arg(long, short)]
    pub out: PathBuf,
    /// FMI version: 3 or 2.
    #[arg(long, default_value = "3", value_parser = ["3", "2"])]
    pub fmi: String,
    /// Solver settings and parameter values baked into the FMU (parameters stay tunable).
    #[command(flatten)]
    pub sim: SimArgs,
}

#[derive(Args, Debug)]
pub struct BodeArgs {
    pub model: PathBuf,
    /// Input (root inport).
    #[arg(long)]
    pub from: String,
    /// Output (root outport).
    #[arg(long)]
    pub to: String,
    /// Operating point: inport values (SI), e.g. --at f_load=-2000.
    #[arg(long = "at", value_name = "NAME=VALUE", value_parser = values::assignment)]
    pub at: Vec<Assignment>,
    /// Frequency range (Hz) and points.
    #[arg(long, default_value_t = 0.5)]
    pub f_lo: f64,
    #[arg(long, default_value_t = 100.0)]
    pub f_hi: f64,
    #[arg(long, default_value_t = 25)]
    pub points: usize,
    /// Write the response as CSV (f, gain dB, phase deg).
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub sim: SimArgs,
}

#[derive(Args, Debug)]
pub struct ArxArgs {
    /// Record to fit on.
    pub fit: PathBuf,
    /// Record to validate on (default: the fit record).
    pub validate: Option<PathBuf>,
    /// Input column.
    #[arg(long, short)]
    pub input: String,
    /// Output column.
    #[arg(long, short)]
    pub output: String,
    #[arg(long, default_value_t = 2)]
    pub na: usize,
    #[arg(long, default_value_t = 2)]
    pub nb: usize,
    #[arg(long, default_value_t = 1)]
    pub nk: usize,
    /// Extended least squares with this many noise-model terms (ARMAX).
    #[arg(long, default_value_t = 0)]
    pub nc: usize,
    #[arg(long = "map", value_name = "NAME=COLUMN[:UNIT]", value_parser = values::column_map)]
    pub map: Vec<ColumnMap>,
}

#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct DiagnoseArgs {
    #[command(subcommand)]
    pub action: Option<DiagnoseAction>,
    #[command(flatten)]
    pub new: NewDiagnoseArgs,
}

#[derive(Subcommand, Debug)]
pub enum DiagnoseAction {
    /// Screen a plan's candidates, or a shard of them: --shard I/N, else the Slurm array
    /// task or Kubernetes indexed job this process is.
    Run {
        plan: PathBuf,
        #[command(flatten)]
        shard: ShardArgs,
        /// The part (JSON) of this shard's screened candidates.
        #[arg(long, short)]
        out: PathBuf,
    },
    /// Merge the shards' parts (every candidate exactly once) and conclude the diagnosis.
    Merge {
        plan: PathBuf,
        #[arg(required = true, num_args = 1..)]
        parts: Vec<PathBuf>,
        #[command(flatten)]
        out: DiagnosisOutputs,
    },
}

#[derive(Args, Debug)]
pub struct NewDiagnoseArgs {
    pub model: Option<PathBuf>,
    #[command(flatten)]
    pub data: DataArgs,
    #[command(flatten)]
    pub sim: SimArgs,
    /// Only these effects (comma separated ids).
    #[arg(long, value_delimiter = ',', value_name = "EFFECT", value_parser = values::effect)]
    pub only: Vec<Effect>,
    #[command(flatten)]
    pub out: DiagnosisOutputs,
    /// Baseline and calibrate, then write the plan of the candidates to screen here
    /// instead of diagnosing (for `diagnose run` shards and `diagnose merge`).
    #[arg(long)]
    pub plan: Option<PathBuf>,
}

/// Where a diagnosis goes besides the terminal.
#[derive(Args, Debug)]
pub struct DiagnosisOutputs {
    #[arg(long)]
    pub json: Option<PathBuf>,
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// Which shard of a plan this process runs.
#[derive(Args, Debug)]
pub struct ShardArgs {
    #[arg(long, value_parser = |s: &str| Shard::parse(s).map_err(|e| e.to_string()))]
    pub shard: Option<Shard>,
    /// Number of shards of a Kubernetes indexed job (JOB_COMPLETION_INDEX).
    #[arg(long)]
    pub shards: Option<usize>,
}

#[derive(Args, Debug)]
pub struct ApplyArgs {
    pub model: PathBuf,
    /// Effect id (see `servoscope effects`).
    #[arg(long, value_parser = values::effect)]
    pub effect: Effect,
    /// Block to attach it to (needed when several blocks qualify).
    #[arg(long)]
    pub block: Option<String>,
    /// Bounded parameters to keep at the model's values, e.g. those the runs do not
    /// determine: --hold R_a,k_TP (the effect's own are always fitted).
    #[arg(long, value_delimiter = ',')]
    pub hold: Vec<String>,
    #[command(flatten)]
    pub data: DataArgs,
    #[command(flatten)]
    pub sim: SimArgs,
    /// The new model (never the input file).
    #[arg(long, short)]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct CompareArgs {
    pub model: PathBuf,
    #[command(flatten)]
    pub data: DataArgs,
    #[command(flatten)]
    pub sim: SimArgs,
    /// Write the figures as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write an HTML report with plots into this folder.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct AuditArgs {
    pub model: PathBuf,
    #[command(flatten)]
    pub data: DataArgs,
    #[command(flatten)]
    pub sim: SimArgs,
    /// Write the findings as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct FitArgs {
    #[command(subcommand)]
    pub action: Option<FitAction>,
    #[command(flatten)]
    pub new: NewFitArgs,
}

#[derive(Subcommand, Debug)]
pub enum FitAction {
    /// Fit from a plan's starts, or a shard of them: --shard I/N, else the Slurm array
    /// task or Kubernetes indexed job this process is.
    Run {
        plan: PathBuf,
        #[command(flatten)]
        shard: ShardArgs,
        /// The part (JSON) of this shard's fits.
        #[arg(long, short)]
        out: PathBuf,
    },
    /// Merge the shards' parts (every start exactly once) and finish the best fit.
    Merge {
        plan: PathBuf,
        #[arg(required = true, num_args = 1..)]
        parts: Vec<PathBuf>,
        #[command(flatten)]
        out: FitOutputs,
    },
}

#[derive(Args, Debug)]
pub struct NewFitArgs {
    pub model: Option<PathBuf>,
    #[command(flatten)]
    pub data: DataArgs,
    #[command(flatten)]
    pub sim: SimArgs,
    /// Parameters to fit (default: every parameter with bounds).
    #[arg(long, value_delimiter = ',')]
    pub params: Vec<String>,
    /// Fit from this many starts (the model's values, then draws over the bounds) and
    /// keep the best.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub starts: u64,
    /// Seed of the drawn starts (start k draws from stream k).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    pub out: FitOutputs,
    /// Write the plan of the starts here instead of fitting (for `fit run` shards and
    /// `fit merge`).
    #[arg(long)]
    pub plan: Option<PathBuf>,
}

/// Where a fit goes besides the terminal.
#[derive(Args, Debug)]
pub struct FitOutputs {
    /// Where to write the fitted model (never the input file).
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write an HTML report of the fitted model against the data into this folder.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// Options shared by every command that simulates.
#[derive(Args, Debug, Clone, Default)]
pub struct SimArgs {
    /// Solver: stiff (default), dopri5, rk4, bs3, heun, euler.
    #[arg(long)]
    pub solver: Option<String>,
    /// Fixed step (explicit solvers) or maximum step (s).
    #[arg(long, value_parser = values::positive_seconds)]
    pub dt: Option<f64>,
    /// Relative tolerance of the variable-step solvers.
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Output interval (s), apart from the solver's step; `run` with data records at the
    /// data's time stamps unless this is given.
    #[arg(long, value_parser = values::positive_seconds)]
    pub output_dt: Option<f64>,
    /// Set a model parameter (SI): --set beta=1.1e9.
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = values::assignment)]
    pub set: Vec<Assignment>,
}

/// Measured data: CSV files (or a suite) and column bindings.
#[derive(Args, Debug, Clone, Default)]
pub struct DataArgs {
    /// Measured CSV file(s); columns named like the model's inports drive them.
    #[arg(long, num_args = 1..)]
    pub data: Vec<PathBuf>,
    /// A suite file (RON) listing experiments, their column maps and parameters.
    #[arg(long)]
    pub suite: Option<PathBuf>,
    /// Bind a model name to a CSV column: --map x=EXP_PosFb:mm.
    #[arg(long = "map", value_name = "NAME=COLUMN[:UNIT]", value_parser = values::column_map)]
    pub map: Vec<ColumnMap>,
    /// Keep only the experiments whose names match (comma separated, `*` wildcard), e.g.
    /// fit on some runs and compare on others: --runs 'L1_*,L2_*'.
    #[arg(long, value_delimiter = ',', value_name = "PATTERN")]
    pub runs: Vec<String>,
}

#[derive(Args, Debug)]
pub struct RunArgs {
    pub model: PathBuf,
    #[command(flatten)]
    pub data: DataArgs,
    #[command(flatten)]
    pub sim: SimArgs,
    /// End time (s) when no data sets the span.
    #[arg(long)]
    pub t_end: Option<f64>,
    /// Output CSV (t then one column per outport, SI); printed to stdout if absent.
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// Extra signals to record, as block.port.
    #[arg(long)]
    pub probe: Vec<String>,
}

#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub action: Option<SweepAction>,
    #[command(flatten)]
    pub new: NewSweepArgs,
}

#[derive(Subcommand, Debug)]
pub enum SweepAction {
    /// Run a plan, or its shard: --shard I/N, else the Slurm array task or Kubernetes
    /// indexed job this process is.
    Run {
        plan: PathBuf,
        #[command(flatten)]
        shard: ShardArgs,
        /// The table (CSV) of this shard's runs.
        #[arg(long, short)]
        out: PathBuf,
        /// Folder for each run's trace.
        #[arg(long)]
        traces: Option<PathBuf>,
    },
    /// Merge the shards' tables: every run of the plan exactly once, in run order.
    Merge {
        plan: PathBuf,
        #[arg(required = true, num_args = 1..)]
        parts: Vec<PathBuf>,
        #[arg(long, short)]
        out: PathBuf,
    },
}

#[derive(Args, Debug)]
pub struct NewSweepArgs {
    pub model: Option<PathBuf>,
    /// Grid axes: 'beta=0.8e9..1.4e9:7,M=18..24:4' (every combination).
    #[arg(long)]
    pub grid: Option<String>,
    /// Number of Monte Carlo runs (with --dist).
    #[arg(long)]
    pub samples: Option<usize>,
    /// A parameter's law: 'beta=normal(1.2e9,5%)' or 'Cd=uniform(0.6,0.7)'.
    #[arg(long = "dist", value_parser = |s: &str| Dist::parse(s).map_err(|e| e.to_string()))]
    pub dist: Vec<(String, Dist)>,
    /// Seed of the Monte Carlo streams (run i draws from stream i).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    pub data: DataArgs,
    #[command(flatten)]
    pub sim: SimArgs,
    /// End time (s) when no data sets the span.
    #[arg(long)]
    pub t_end: Option<f64>,
    /// The table (CSV): one row per run and experiment.
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// Folder for each run's trace.
    #[arg(long)]
    pub traces: Option<PathBuf>,
    /// Write the run list here instead of running it.
    #[arg(long)]
    pub plan: Option<PathBuf>,
}
