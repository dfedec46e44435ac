//! A sweep's table as Parquet: `run` as INT64, the swept parameters and the figures as
//! DOUBLE (an empty cell is a null), `experiment` and `status` as UTF-8 strings. Read
//! back, the numbers print as the CSV cells they came from, so a merge of Parquet parts
//! is the merge of CSV parts.

use super::table::{cell, Table};
use parquet::basic::{Compression, ConvertedType, Repetition, Type as Physical};
use parquet::data_type::{ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::properties::WriterProperties;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::record::Field;
use parquet::schema::types::Type;
use servoscope_engine::atomic_file::atomic_write;
use servoscope_engine::error::{Error, Result};
use std::path::Path;
use std::sync::Arc;

/// What a column holds.
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Index,
    Number,
    Text,
}

/// The kinds of a sweep table's columns: run, parameters..., experiment, status, figures.
fn kinds(header: &[String]) -> Vec<Kind> {
    let text_from = header
        .windows(2)
        .position(|w| w[0] == "experiment" && w[1] == "status");
    (0..header.len())
        .map(|i| match (i, text_from) {
            (0, _) => Kind::Index,
            (i, Some(t)) if i == t || i == t + 1 => Kind::Text,
            _ => Kind::Number,
        })
        .collect()
}

/// Writes `table` as Parquet (Snappy), atomically.
pub fn write(table: &Table, path: &Path) -> Result<()> {
    let err = |e: parquet::errors::ParquetError| Error::Usage(format!("{}: {e}", path.display()));
    let kinds = kinds(&table.header);
    let fields = table
        .header
        .iter()
        .zip(&kinds)
        .map(|(name, kind)| {
            let t = match kind {
                Kind::Index => Type::primitive_type_builder(name, Physical::INT64)
                    .with_repetition(Repetition::REQUIRED),
                Kind::Number => Type::primitive_type_builder(name, Physical::DOUBLE)
                    .with_repetition(Repetition::OPTIONAL),
                Kind::Text => Type::primitive_type_builder(name, Physical::BYTE_ARRAY)
                    .with_repetition(Repetition::REQUIRED)
                    .with_converted_type(ConvertedType::UTF8),
            };
            t.build().map(Arc::new)
        })
        .collect::<std::result::Result<Vec<_>, _>>()
        .map_err(err)?;
    let schema = Type::group_type_builder("sweep")
        .with_fields(fields)
        .build()
        .map_err(err)?;
    let props = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .build();
    let mut writer =
        SerializedFileWriter::new(Vec::new(), Arc::new(schema), Arc::new(props)).map_err(err)?;
    let mut group = writer.next_row_group().map_err(err)?;
    let mut c = 0;
    while let Some(mut column) = group.next_column().map_err(err)? {
        let cells = table.rows.iter().map(|r| r[c].as_str());
        let bad = |row: usize, text: &str| {
            Error::Data(format!(
                "{}: row {row}, column {}: '{text}' is not a number",
                path.display(),
                table.header[c]
            ))
        };
        match kinds[c] {
            Kind::Index => {
                let values = cells
                    .enumerate()
                    .map(|(k, s)| s.parse::<i64>().map_err(|_| bad(k + 2, s)))
                    .collect::<Result<Vec<_>>>()?;
                column
                    .typed::<Int64Type>()
                    .write_batch(&values, None, None)
                    .map_err(err)?;
            }
            Kind::Number => {
                let (mut values, mut defined) = (Vec::new(), Vec::new());
                for (k, s) in cells.enumerate() {
                    defined.push(i16::from(!s.is_empty()));
                    if !s.is_empty() {
                        values.push(s.parse::<f64>().map_err(|_| bad(k + 2, s))?);
                    }
                }
                column
                    .typed::<DoubleType>()
                    .write_batch(&values, Some(&defined), None)
                    .map_err(err)?;
            }
            Kind::Text => {
                let values: Vec<ByteArray> = cells.map(ByteArray::from).collect();
                column
                    .typed::<ByteArrayType>()
                    .write_batch(&values, None, None)
                    .map_err(err)?;
            }
        }
        column.close().map_err(err)?;
        c += 1;
    }
    group.close().map_err(err)?;
    let bytes = writer.into_inner().map_err(err)?;
    atomic_write(path, &bytes)
}

/// Reads a table that [`write`] wrote.
pub fn read(path: &Path) -> Result<Table> {
    let err = |e: parquet::errors::ParquetError| Error::Data(format!("{}: {e}", path.display()));
    let file = std::fs::File::open(path)
        .map_err(|e| Error::Load(format!("{}: cannot read: {e}", path.display())))?;
    let reader = SerializedFileReader::new(file).map_err(err)?;
    let header: Vec<String> = reader
        .metadata()
        .file_metadata()
        .schema_descr()
        .columns()
        .iter()
        .map(|c| c.name().to_string())
        .collect();
    let mut rows = Vec::new();
    for row in reader.get_row_iter(None).map_err(err)? {
        let row = row.map_err(err)?;
        let cells = row
            .get_column_iter()
            .map(|(name, field)| match field {
                Field::Long(i) => Ok(i.to_string()),
                Field::Double(v) => Ok(cell(Some(*v))),
                Field::Null => Ok(String::new()),
                Field::Str(s) => Ok(s.clone()),
                other => Err(Error::Data(format!(
                    "{}: column {name} holds {other}, not a sweep's value",
                    path.display()
                ))),
            })
            .collect::<Result<Vec<_>>>()?;
        rows.push(cells);
    }
    Ok(Table { header, rows })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> Table {
        let header = ["run", "beta", "experiment", "status", "x_final", "x_nrmse"];
        let rows = [
            ["0", "1200000000", "step", "ok", "0.001", "1.5e-7"],
            ["1", "-3.25e-5", "step", "error: diverged", "", ""],
            ["2", "0.5", "sine", "ok", "nan", "inf"],
        ];
        Table {
            header: header.iter().map(|s| s.to_string()).collect(),
            rows: rows
                .iter()
                .map(|r| r.iter().map(|s| s.to_string()).collect())
                .collect(),
        }
    }

    #[test]
    fn columns_have_their_types_and_the_cells_come_back() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        write(&table(), &path).unwrap();
        // Read with the format's own record reader: typed columns, nulls for empty cells.
        let reader = SerializedFileReader::new(std::fs::File::open(&path).unwrap()).unwrap();
        let rows: Vec<_> = reader
            .get_row_iter(None)
            .unwrap()
            .map(|r| r.unwrap())
            .collect();
        let second: Vec<&Field> = rows[1].get_column_iter().map(|(_, f)| f).collect();
        assert_eq!(second[0], &Field::Long(1));
        assert_eq!(second[1], &Field::Double(-3.25e-5));
        assert_eq!(second[3], &Field::Str("error: diverged".into()));
        assert_eq!(second[4], &Field::Null);
        assert_eq!(read(&path).unwrap(), table());
    }

    #[test]
    fn a_cell_that_is_no_number_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let mut t = table();
        t.rows[2][4] = "lots".into();
        let e = write(&t, &dir.path().join("t.parquet")).unwrap_err();
        assert!(
            e.to_string().contains("row 4, column x_final: 'lots'"),
            "{e}"
        );
    }
}
