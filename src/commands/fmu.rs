//! `servoscope fmu MODEL -o actuator.fmu [--fmi 3|2]`: export a co-simulation FMU.

use super::common::{guard_output, load_model, overrides, registry, settings};
use crate::args::FmuArgs;
use servoscope_engine::Result;
use servoscope_fmu::export::{export, find_library};
use servoscope_fmu::FmiVersion;

pub fn fmu(a: &FmuArgs) -> Result<()> {
    guard_output(&a.model, &a.out)?;
    let mut model = load_model(&a.model)?.with_overrides(&overrides(&a.sim))?;
    model.diagram.simulation = settings(&model, &a.sim);
    let version = if a.fmi == "2" {
        FmiVersion::V2
    } else {
        FmiVersion::V3
    };
    let library = find_library()?;
    let e = export(&model, &registry(), version, &library, &a.out)?;
    println!(
        "{}: FMI {} co-simulation FMU '{}' ({} inputs, {} outputs, {} parameters), token {}",
        a.out.display(),
        version.number(),
        e.identifier,
        e.inputs,
        e.outputs,
        e.parameters,
        e.token
    );
    Ok(())
}
