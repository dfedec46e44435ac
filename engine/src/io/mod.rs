//! Files at the engine's edges: bench CSV files in, result files out (written atomically).

pub mod csv;

pub use self::csv::{
    atomic_write, read_table, read_table_from, write_table, ColumnMap, ReadOptions, Table,
};
