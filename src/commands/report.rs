//! Printing failure regions and writing the reports the library assembles.

use servoscope_analysis::regions::Region;
use servoscope_analysis::report::{write_report, Report};
use servoscope_engine::Result;
use std::path::Path;

pub fn print_regions(regions: &[Region]) {
    if regions.is_empty() {
        println!("where it fails: nowhere above the noise");
        return;
    }
    println!("where it fails:");
    for r in regions {
        println!("  - {}", r.text);
    }
}

/// Writes `report` into `dir` and says where.
pub fn write(dir: &Path, report: &Report) -> Result<()> {
    let index = write_report(dir, report)?;
    println!("report: {}", index.display());
    Ok(())
}
