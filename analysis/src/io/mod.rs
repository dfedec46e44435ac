//! Files at the edges: bench CSV files in, result files out (written atomically).

pub mod csv;
pub mod json;
pub mod real;

pub use self::csv::{read_table, read_table_from, write_table, ColumnMap, ReadOptions, Table};
pub use self::json::{read_json, write_json};
pub use self::real::Real;
pub use servoscope_engine::atomic_file::atomic_write;
