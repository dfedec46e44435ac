//! One module per command; each is a thin layer over library calls.

mod arx;
mod audit;
mod blocks;
mod bode;
mod check;
mod codegen;
mod common;
mod compare;
mod demo;
mod diagnose;
mod fit;
mod fmu;
mod report;
mod run;
mod sweep;

use crate::args::{Cli, Command};
use servoscope_engine::Result;

pub fn dispatch(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Demo { out } => demo::demo(&out),
        Command::Check { model } => check::check(&model),
        Command::Run(a) => run::run(&a),
        Command::Compare(a) => compare::compare(&a),
        Command::Audit(a) => audit::audit(&a),
        Command::Fit(a) => fit::fit(&a),
        Command::Effects => diagnose::list_effects(),
        Command::Blocks { kind } => blocks::blocks(kind.as_deref()),
        Command::Arx(a) => arx::arx(&a),
        Command::Sweep(a) => sweep::sweep(a),
        Command::Bode(a) => bode::bode(&a),
        Command::Diagnose(a) => diagnose::diagnose(&a),
        Command::Apply(a) => diagnose::apply(&a),
        Command::Codegen { model, out } => codegen::codegen(&model, &out),
        Command::Fmu(a) => fmu::fmu(&a),
    }
}
