//! `servoscope codegen MODEL -o FILE.rs`: the model's evaluation kernel as Rust source.

use super::common::{guard_output, load_model, registry};
use servoscope_engine::codegen::{kernel_source, HEADER};
use servoscope_engine::expr::Scope;
use servoscope_engine::{Error, Result};
use std::path::Path;

pub fn codegen(path: &Path, out: &Path) -> Result<()> {
    guard_output(path, out)?;
    let a_kernel = std::fs::read_to_string(out).is_ok_and(|s| s.starts_with(HEADER));
    if out.exists() && !a_kernel {
        return Err(Error::Usage(format!(
            "{}: exists and is not a generated kernel; refusing to overwrite it",
            out.display()
        )));
    }
    let model = load_model(path)?;
    let compiled = model.compile(&registry(), &Scope::new())?;
    let name = if model.diagram.name.is_empty() {
        path.file_stem().and_then(|s| s.to_str()).unwrap_or("model")
    } else {
        &model.diagram.name
    };
    let origin = path.to_string_lossy().replace('\\', "/");
    let source = kernel_source(&compiled, name, &origin)?;
    servoscope_analysis::io::atomic_write(out, source.as_bytes())?;
    println!(
        "{}: kernel of '{name}' ({} blocks, {} states)",
        out.display(),
        compiled.blocks().len(),
        compiled.n_states()
    );
    Ok(())
}
