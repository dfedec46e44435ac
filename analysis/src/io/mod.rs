//! Files at the edges: bench CSV files in, result files out (written atomically).

pub mod csv;

pub use self::csv::{read_table, read_table_from, write_table, ColumnMap, ReadOptions, Table};
pub use servoscope_engine::atomic_file::atomic_write;
