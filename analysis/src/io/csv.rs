//! Bench CSV files: reading them into SI [`Table`]s and writing result tables.
//!
//! Reading accepts what benches and spreadsheets export: comma, semicolon or tab
//! separators (sniffed from the header), decimal commas with `;` or tab, units in the
//! header (`p_a [bar]`, `x(mm)`), a UTF-8 BOM, quotes and blanks around cells. The file
//! is read record by record and only the time column and the wanted columns are kept.
//! Every problem is reported as one line naming the file, the row (1-based file line,
//! header = 1) and the column.

use indexmap::IndexMap;
use servoscope_engine::atomic_file::atomic_write_with;
use servoscope_engine::error::{Error, Result};
use servoscope_engine::suggest::did_you_mean;
use servoscope_engine::units::{known_units, parse_unit, Quantity, Unit, UNITS};
use std::fmt;
use std::fs::File;
use std::io::{self, Read, Write};
use std::path::Path;
use std::str::FromStr;

/// How many bytes at the start of a file are looked at to sniff the separator.
const SNIFF_BYTES: usize = 64 * 1024;
/// The longest line accepted: longer ones are not row-per-line data (a binary blob, a
/// file without line breaks) and would otherwise be buffered whole.
const MAX_LINE_BYTES: usize = 1 << 20;
/// How many bytes at the start of a file must be text (no NUL, valid UTF-8).
const TEXT_CHECK_BYTES: usize = 1024;
const BOM: &[u8] = b"\xEF\xBB\xBF";

/// One data file, time and columns in SI.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// The file name, for messages.
    pub source: String,
    /// Time in s, strictly increasing.
    pub time: Vec<f64>,
    /// The kept columns in SI, by model name, in file order (the time column is not among them).
    pub columns: IndexMap<String, Vec<f64>>,
    /// The unit each kept column had in the header or its `--map`; `None` if none (SI assumed).
    pub units: IndexMap<String, Option<Unit>>,
    /// Every column name of the file's header (units stripped), for messages.
    pub header: Vec<String>,
}

impl Table {
    /// A table built in memory: time and SI columns, named `source` in messages; the
    /// header is `t` and the column names, no units.
    pub fn from_si(source: &str, time: Vec<f64>, columns: IndexMap<String, Vec<f64>>) -> Table {
        Table {
            source: source.to_string(),
            units: columns.keys().map(|k| (k.clone(), None)).collect(),
            header: std::iter::once("t".to_string())
                .chain(columns.keys().cloned())
                .collect(),
            time,
            columns,
        }
    }

    /// The values of a kept column, in SI.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns.get(name).map(Vec::as_slice)
    }

    /// The number of data rows.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// True if the table has no rows (never the case for a table read from a file).
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Checks that every name is a kept column; the error lists the file's columns,
    /// suggests a close one and how to bind it with `--map`.
    pub fn require(&self, names: &[&str]) -> Result<()> {
        let missing: Vec<&str> = names
            .iter()
            .copied()
            .filter(|n| !self.columns.contains_key(*n))
            .collect();
        let Some(first) = missing.first() else {
            return Ok(());
        };
        let mut msg = format!(
            "{}: missing column '{first}' (columns: {}",
            self.source,
            name_list(&self.header)
        );
        let hint = did_you_mean(first, self.header.iter().map(String::as_str));
        let hint = hint.trim().trim_start_matches('(').trim_end_matches(')');
        if !hint.is_empty() {
            msg.push_str("; ");
            msg.push_str(hint);
        }
        msg.push_str(&format!("); use --map {first}=COLUMN"));
        if missing.len() > 1 {
            let others: Vec<String> = missing[1..].iter().map(|n| format!("'{n}'")).collect();
            msg.push_str(&format!(" (also missing: {})", others.join(", ")));
        }
        Err(Error::Data(msg))
    }
}

/// `--map NAME=COLUMN[:UNIT]`: bind a model name to a differently named column, optionally with its unit.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ColumnMap {
    /// The name the model uses.
    pub name: String,
    /// The column's name in the file (with or without its header unit).
    pub column: String,
    /// The unit of the file's values, overriding the header's.
    pub unit: Option<String>,
}

impl FromStr for ColumnMap {
    type Err = Error;

    /// Parses `NAME=COLUMN` or `NAME=COLUMN:UNIT` (the last `:` starts the unit).
    fn from_str(spec: &str) -> Result<Self> {
        let bad = |why: &str| {
            Error::Usage(format!(
                "--map {spec}: {why}; expected NAME=COLUMN or NAME=COLUMN:UNIT, e.g. x=EXP_PosFb:mm"
            ))
        };
        let (name, rest) = spec.split_once('=').ok_or_else(|| bad("no '='"))?;
        let (column, unit) = match rest.rsplit_once(':') {
            Some((column, unit)) => (column, Some(unit.trim())),
            None => (rest, None),
        };
        let (name, column) = (name.trim(), column.trim());
        if name.is_empty() {
            return Err(bad("NAME is empty"));
        }
        if column.is_empty() {
            return Err(bad("COLUMN is empty"));
        }
        match unit {
            Some("") => return Err(bad("UNIT is empty")),
            Some(u) if lookup_unit(u).is_none() => {
                return Err(Error::Usage(format!(
                    "--map {spec}: unknown unit '{u}' (known units: {})",
                    known_units()
                )))
            }
            _ => {}
        }
        Ok(ColumnMap {
            name: name.to_string(),
            column: column.to_string(),
            unit: unit.map(str::to_string),
        })
    }
}

impl fmt::Display for ColumnMap {
    /// Renders the map as it is written on the command line.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}={}", self.name, self.column)?;
        match &self.unit {
            Some(u) => write!(f, ":{u}"),
            None => Ok(()),
        }
    }
}

/// What to read from a data file.
#[derive(Clone, Debug, Default)]
pub struct ReadOptions {
    /// Columns bound to model names; a mapped column is stored under its model name only.
    pub maps: Vec<ColumnMap>,
    /// Model names to keep; `None` keeps all. Names that are absent are no error here:
    /// see [`Table::require`].
    pub keep: Option<Vec<String>>,
}

/// Reads a CSV file into an SI table; see [`read_table_from`].
pub fn read_table(path: &Path, opts: &ReadOptions) -> Result<Table> {
    let source = path.display().to_string();
    let file = File::open(path).map_err(|e| Error::Load(format!("{source}: cannot open: {e}")))?;
    read_table_from(file, &source, opts)
}

/// Reads CSV data from `reader` into an SI table, streaming; `source` names it in messages.
pub fn read_table_from(mut reader: impl Read, source: &str, opts: &ReadOptions) -> Result<Table> {
    let data = |msg: String| Error::Data(format!("{source}: {msg}"));

    // Look at the start of the file, then hand the csv reader that start plus the rest.
    let mut head = Vec::with_capacity(SNIFF_BYTES);
    (&mut reader)
        .take(SNIFF_BYTES as u64)
        .read_to_end(&mut head)
        .map_err(|e| Error::Load(format!("{source}: cannot read: {e}")))?;
    if head.starts_with(BOM) {
        head.drain(..BOM.len());
    }
    let delimiter = sniff(&head).map_err(data)?;
    let decimal_comma = delimiter != b',';
    let mut rdr = ::csv::ReaderBuilder::new()
        .delimiter(delimiter)
        .has_headers(false)
        .flexible(true)
        .trim(::csv::Trim::All)
        .buffer_capacity(SNIFF_BYTES)
        .from_reader(LineGuard::new(io::Cursor::new(head).chain(reader)));
    let mut rec = ::csv::ByteRecord::new();
    let mut next = |rec: &mut ::csv::ByteRecord| -> Result<bool> {
        loop {
            let more = rdr.read_byte_record(rec).map_err(|e| match e.kind() {
                ::csv::ErrorKind::Io(e) if e.kind() == io::ErrorKind::InvalidData => {
                    data(e.to_string())
                }
                ::csv::ErrorKind::Io(e) => Error::Load(format!("{source}: cannot read: {e}")),
                _ => data(e.to_string()),
            })?;
            if !more || !rec.iter().all(<[u8]>::is_empty) {
                return Ok(more);
            }
        }
    };

    if !next(&mut rec)? {
        return Err(data("empty file".into()));
    }
    let cells: Vec<HeaderCell> = rec
        .iter()
        .map(|c| HeaderCell::parse(&String::from_utf8_lossy(c)))
        .collect();
    let header: Vec<String> = cells.iter().map(|c| c.name.clone()).collect();
    let plan = Plan::new(&cells, opts).map_err(data)?;
    // Trailing unnamed header cells (a trailing separator) need not be in the rows.
    let width = cells
        .iter()
        .rposition(|c| !c.name.is_empty())
        .map_or(0, |i| i + 1);

    let mut time = Vec::new();
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); plan.kept.len()];
    while next(&mut rec)? {
        let row = rec.position().map_or(0, |p| p.line());
        if rec.len() < width || rec.iter().skip(cells.len()).any(|f| !f.is_empty()) {
            return Err(data(format!(
                "row {row}: {} fields, expected {} as in the header",
                rec.len(),
                cells.len()
            )));
        }
        let cell = |idx: usize, factor: f64| {
            parse_cell(&rec[idx], decimal_comma, factor)
                .map_err(|why| data(format!("row {row}, column '{}': {why}", cells[idx].name)))
        };
        let t = cell(plan.time_idx, plan.time_factor)?;
        if let Some(&prev) = time.last() {
            if t <= prev {
                return Err(data(format!(
                    "row {row}: time {} s is not after the previous {} s",
                    fmt_time(t),
                    fmt_time(prev)
                )));
            }
        }
        time.push(t);
        for (k, v) in plan.kept.iter().zip(&mut values) {
            v.push(cell(k.idx, k.unit.map_or(1.0, |u| u.factor))?);
        }
    }
    if time.is_empty() {
        return Err(data("no data rows".into()));
    }

    let mut table = Table {
        source: source.to_string(),
        time,
        columns: IndexMap::new(),
        units: IndexMap::new(),
        header,
    };
    for (k, v) in plan.kept.into_iter().zip(values) {
        table.units.insert(k.name.clone(), k.unit);
        table.columns.insert(k.name, v);
    }
    Ok(table)
}

/// Writes `t` then one column per name (SI, comma-separated), atomically: a temp file in
/// the same directory, renamed on success; on any failure the target is neither created
/// nor truncated.
pub fn write_table(path: &Path, names: &[&str], time: &[f64], columns: &[&[f64]]) -> Result<()> {
    let p = path.display();
    if names.len() != columns.len() {
        return Err(Error::Usage(format!(
            "{p}: {} column names for {} columns",
            names.len(),
            columns.len()
        )));
    }
    for (name, column) in names.iter().zip(columns) {
        if column.len() != time.len() {
            return Err(Error::Usage(format!(
                "{p}: column '{name}' has {} values for {} time points",
                column.len(),
                time.len()
            )));
        }
    }
    atomic_write_with(path, |w| {
        let mut line = String::from("t");
        for name in names {
            line.push(',');
            push_name(&mut line, name);
        }
        line.push('\n');
        w.write_all(line.as_bytes())?;
        for (i, &t) in time.iter().enumerate() {
            line.clear();
            push_number(&mut line, t);
            for column in columns {
                line.push(',');
                push_number(&mut line, column[i]);
            }
            line.push('\n');
            w.write_all(line.as_bytes())?;
        }
        Ok(())
    })
}

/// A header cell split into name and unit text.
struct HeaderCell {
    /// The cell as written (trimmed), so `--map` can name `p_a [bar]` too.
    raw: String,
    name: String,
    unit: Option<String>,
}

impl HeaderCell {
    /// Splits `name[unit]`, `name [unit]`, `name (unit)` or a bare `name`.
    fn parse(cell: &str) -> HeaderCell {
        let unquote = |s: &str| s.trim().trim_matches(['"', '\'']).trim().to_string();
        let raw = unquote(cell);
        for (open, close) in [('[', ']'), ('(', ')')] {
            let Some(inner) = raw.strip_suffix(close) else {
                continue;
            };
            let Some(i) = inner.rfind(open) else {
                continue;
            };
            let (name, unit) = (unquote(&inner[..i]), inner[i + 1..].trim());
            if !name.is_empty() {
                let unit = (!unit.is_empty()).then(|| unit.to_string());
                return HeaderCell { raw, name, unit };
            }
        }
        HeaderCell {
            name: raw.clone(),
            raw,
            unit: None,
        }
    }
}

/// A column to keep: where it is in the file, its model name and unit.
struct Kept {
    idx: usize,
    name: String,
    unit: Option<Unit>,
}

/// Which file columns become the time and the kept columns.
struct Plan {
    time_idx: usize,
    time_factor: f64,
    kept: Vec<Kept>,
}

impl Plan {
    fn new(cells: &[HeaderCell], opts: &ReadOptions) -> Result<Plan, String> {
        let names: Vec<&str> = cells.iter().map(|c| c.name.as_str()).collect();
        let wanted = |name: &str| {
            opts.keep
                .as_ref()
                .is_none_or(|k| k.iter().any(|n| n == name))
        };
        let is_time =
            |name: &str| name.eq_ignore_ascii_case("t") || name.eq_ignore_ascii_case("time");

        // Resolve the maps to column indices.
        let mut mapped = Vec::new();
        for (i, m) in opts.maps.iter().enumerate() {
            if opts.maps[..i].iter().any(|o| o.name == m.name) {
                return Err(format!("--map {}: '{}' is mapped twice", m, m.name));
            }
            let idx = cells
                .iter()
                .position(|c| c.name == m.column || c.raw == m.column)
                .ok_or_else(|| {
                    format!(
                        "--map {m}: no column '{}'{}; columns: {}",
                        m.column,
                        did_you_mean(&m.column, names.iter().copied()),
                        name_list(&names)
                    )
                })?;
            mapped.push((m, idx));
        }

        // Time: a map to t/time, else t or time, else a name ending in "time", else the first.
        let time_map = mapped.iter().position(|(m, _)| is_time(&m.name));
        let time_idx = match time_map {
            Some(i) => mapped[i].1,
            None => names
                .iter()
                .position(|n| is_time(n))
                .or_else(|| {
                    names
                        .iter()
                        .position(|n| n.to_lowercase().ends_with("time"))
                })
                .unwrap_or(0),
        };
        let time_unit = column_unit(&cells[time_idx], time_map.map(|i| mapped[i].0))?;
        if let Some(u) = time_unit.filter(|u| u.quantity != Quantity::Time) {
            return Err(format!(
                "time column '{}' has unit {}; expected s or ms",
                cells[time_idx].name, u.symbol
            ));
        }

        let mut kept = Vec::new();
        for &(m, idx) in &mapped {
            if !is_time(&m.name) && wanted(&m.name) {
                let unit = column_unit(&cells[idx], Some(m))?;
                kept.push(Kept {
                    idx,
                    name: m.name.clone(),
                    unit,
                });
            }
        }
        for (idx, cell) in cells.iter().enumerate() {
            let skip = idx == time_idx
                || cell.name.is_empty()
                || !wanted(&cell.name)
                || mapped.iter().any(|&(m, i)| i == idx || m.name == cell.name);
            if skip {
                continue;
            }
            if kept.iter().any(|k| k.name == cell.name) {
                return Err(format!(
                    "column '{}' appears twice in the header",
                    cell.name
                ));
            }
            let unit = column_unit(cell, None)?;
            kept.push(Kept {
                idx,
                name: cell.name.clone(),
                unit,
            });
        }
        kept.sort_by_key(|k| k.idx);
        Ok(Plan {
            time_idx,
            time_factor: time_unit.map_or(1.0, |u| u.factor),
            kept,
        })
    }
}

/// The unit of a column: its map's if given, else its header's.
fn column_unit(cell: &HeaderCell, map: Option<&ColumnMap>) -> Result<Option<Unit>, String> {
    if let Some(m) = map {
        if let Some(u) = &m.unit {
            return lookup_unit(u).map(Some).ok_or_else(|| {
                format!(
                    "--map {m}: unknown unit '{u}' (known units: {})",
                    known_units()
                )
            });
        }
    }
    let Some(u) = &cell.unit else {
        return Ok(None);
    };
    lookup_unit(u).map(Some).ok_or_else(|| {
        format!(
            "column '{}' has unknown unit '{u}' (known units: {}); set one with --map {}={}:UNIT ('-' for none)",
            cell.name,
            known_units(),
            map.map_or(&cell.name, |m| &m.name),
            cell.name
        )
    })
}

/// A unit symbol, exactly or, failing that, ignoring case if that is unambiguous ("BAR", "Mpa").
fn lookup_unit(symbol: &str) -> Option<Unit> {
    parse_unit(symbol).or_else(|| {
        let s = symbol.trim();
        let mut matches = UNITS.iter().filter(|u| u.symbol.eq_ignore_ascii_case(s));
        match (matches.next(), matches.next()) {
            (Some(u), None) => Some(*u),
            _ => None,
        }
    })
}

/// Checks that the start of the file is text and picks the separator of the header line.
fn sniff(head: &[u8]) -> Result<u8, String> {
    let start = &head[..head.len().min(TEXT_CHECK_BYTES)];
    let utf8 = match std::str::from_utf8(start) {
        Ok(_) => true,
        // A character cut by the end of the checked bytes is fine.
        Err(e) => e.error_len().is_none() && head.len() > start.len(),
    };
    if start.contains(&0) || !utf8 {
        return Err(
            "not a text CSV file (binary data, or a UTF-16 export: save it as UTF-8 CSV)".into(),
        );
    }
    let mut lines = head
        .split(|&b| b == b'\n' || b == b'\r')
        .map(<[u8]>::trim_ascii)
        .filter(|l| !l.is_empty());
    let header = lines.next().ok_or("empty file")?;
    // On a tie the later one wins: ';' over tab over ','.
    let (delimiter, count) = [b',', b'\t', b';']
        .into_iter()
        .map(|d| (d, count_unquoted(header, d)))
        .max_by_key(|&(_, n)| n)
        .unwrap_or((b',', 0));
    if count == 0 {
        let data_has_separators = lines
            .next()
            .is_some_and(|l| l.iter().any(|b| matches!(b, b',' | b';' | b'\t' | b' ')));
        // other separators people use ('|', ':') in the header itself
        let header_has_other = header.iter().any(|b| matches!(b, b'|' | b':'));
        if data_has_separators || header_has_other {
            return Err(
                "found one column; expected comma, semicolon or tab separated values".into(),
            );
        }
    }
    Ok(delimiter)
}

/// A reader that fails, naming the row, once a line exceeds [`MAX_LINE_BYTES`], so that
/// a huge file without line breaks is refused after a megabyte instead of read whole.
struct LineGuard<R> {
    inner: R,
    /// Bytes since the last line break, and the 1-based line they belong to.
    run: usize,
    line: u64,
}

impl<R: Read> LineGuard<R> {
    fn new(inner: R) -> Self {
        LineGuard {
            inner,
            run: 0,
            line: 1,
        }
    }
}

impl<R: Read> Read for LineGuard<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        for &b in &buf[..n] {
            if b == b'\n' {
                self.run = 0;
                self.line += 1;
            } else {
                self.run += 1;
            }
        }
        if self.run > MAX_LINE_BYTES {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                format!(
                    "row {}: a line longer than {} MiB; not a CSV data file (one row per line)",
                    self.line,
                    MAX_LINE_BYTES >> 20
                ),
            ));
        }
        Ok(n)
    }
}

/// How often `byte` occurs in `line` outside double quotes.
fn count_unquoted(line: &[u8], byte: u8) -> usize {
    let mut quoted = false;
    let mut n = 0;
    for &b in line {
        if b == b'"' {
            quoted = !quoted;
        } else if b == byte && !quoted {
            n += 1;
        }
    }
    n
}

/// Parses one cell (already trimmed) and converts it to SI with `factor`.
fn parse_cell(cell: &[u8], decimal_comma: bool, factor: f64) -> Result<f64, String> {
    let text = String::from_utf8_lossy(cell);
    if text.is_empty() {
        return Err("empty cell, expected a number".into());
    }
    let parsed = if decimal_comma && text.contains(',') {
        text.replacen(',', ".", 1).parse::<f64>()
    } else {
        text.parse::<f64>()
    };
    match parsed {
        Err(_) => Err(format!("cannot read '{text}' as a number")),
        Ok(v) if v.is_nan() => Err(format!("'{text}' is NaN")),
        Ok(v) if !(v * factor).is_finite() => Err(format!("'{text}' is not finite")),
        Ok(v) => Ok(v * factor),
    }
}

/// A time for messages: up to nanoseconds, without trailing zeros.
fn fmt_time(t: f64) -> String {
    let s = format!("{t:.9}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// Column names for messages, shortened when there are many.
fn name_list<S: AsRef<str>>(names: &[S]) -> String {
    const MAX: usize = 30;
    let mut list: Vec<&str> = names.iter().take(MAX).map(AsRef::as_ref).collect();
    let more;
    if names.len() > MAX {
        more = format!("... ({} more)", names.len() - MAX);
        list.push(&more);
    }
    list.join(", ")
}

/// Appends a header name, quoted if it holds a separator, a quote or a line break.
fn push_name(line: &mut String, name: &str) {
    if name.contains([',', '"', '\n', '\r']) || name.trim() != name {
        line.push('"');
        line.push_str(&name.replace('"', "\"\""));
        line.push('"');
    } else {
        line.push_str(name);
    }
}

/// Appends a number in its shortest form that reads back exactly.
fn push_number(line: &mut String, v: f64) {
    use std::fmt::Write as _;
    let plain = v == 0.0 || (1e-4..1e15).contains(&v.abs()) || !v.is_finite();
    let _ = if plain {
        write!(line, "{v}")
    } else {
        write!(line, "{v:e}")
    };
}

#[cfg(test)]
mod tests {
    use super::*;
    use servoscope_engine::atomic_file::atomic_write;
    use std::fs;

    fn read(text: &str) -> Result<Table> {
        read_with(text, &ReadOptions::default())
    }

    fn read_with(text: &str, opts: &ReadOptions) -> Result<Table> {
        read_table_from(text.as_bytes(), "file.csv", opts)
    }

    fn maps(specs: &[&str]) -> ReadOptions {
        ReadOptions {
            maps: specs.iter().map(|s| s.parse().unwrap()).collect(),
            keep: None,
        }
    }

    /// The message of an error, checking it is a data error.
    fn data_err(r: Result<Table>) -> String {
        match r {
            Err(Error::Data(msg)) => msg,
            other => panic!("expected a data error, got {other:?}"),
        }
    }

    fn close(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(x, y)| (x - y).abs() <= 1e-12 * y.abs().max(1e-12))
    }

    #[test]
    fn reads_comma_separated_si_values() {
        let t = read("t,x,p_a\n0,1,2\n0.5,3,4\n").unwrap();
        assert_eq!(t.source, "file.csv");
        assert_eq!(t.len(), 2);
        assert_eq!(t.time, [0.0, 0.5]);
        assert_eq!(t.column("x"), Some(&[1.0, 3.0][..]));
        assert_eq!(t.column("p_a"), Some(&[2.0, 4.0][..]));
        assert_eq!(t.column("t"), None, "time is not among the columns");
        assert_eq!(t.units["x"], None);
        assert_eq!(t.header, ["t", "x", "p_a"]);
    }

    #[test]
    fn semicolon_and_tab_files_accept_decimal_commas() {
        let t = read("t;x [mm]\n0;0,5\n0,001;1,5\n").unwrap();
        assert!(close(&t.time, &[0.0, 0.001]));
        assert!(close(t.column("x").unwrap(), &[0.5e-3, 1.5e-3]));
        let t = read("t\tp [bar]\r\n0\t1,5\r\n1\t2.5\r\n").unwrap();
        assert!(close(t.column("p").unwrap(), &[1.5e5, 2.5e5]));
        // With commas as separators a decimal comma is a ragged row.
        let msg = data_err(read("t,x\n0,0,5\n"));
        assert!(msg.contains("row 2: 3 fields, expected 2"), "{msg}");
    }

    #[test]
    fn header_units_in_all_forms_are_converted_to_si() {
        let t = read(
            "time [ms],a[mm],b [kPa],c (rpm),d(-),e,f [BAR]\n0,1,2,30,4,5,1\n10,1,2,30,4,5,1\n",
        )
        .unwrap();
        assert!(close(&t.time, &[0.0, 0.01]));
        assert!(close(t.column("a").unwrap(), &[1e-3; 2]));
        assert!(close(t.column("b").unwrap(), &[2e3; 2]));
        assert!(close(t.column("c").unwrap(), &[std::f64::consts::PI; 2]));
        assert_eq!(t.column("d").unwrap(), [4.0; 2]);
        assert_eq!(t.column("e").unwrap(), [5.0; 2]);
        assert!(close(t.column("f").unwrap(), &[1e5; 2]));
        assert_eq!(t.units["a"].unwrap().symbol, "mm");
        assert_eq!(t.units["c"].unwrap().symbol, "rpm");
        assert_eq!(t.units["f"].unwrap().symbol, "bar");
        assert_eq!(t.units["e"], None);
        assert_eq!(t.header, ["time", "a", "b", "c", "d", "e", "f"]);
    }

    #[test]
    fn bom_quotes_and_blanks_are_trimmed() {
        let t = read("\u{feff}\"time (ms)\" , \"p_a [bar]\" ,' x '\n 0 , 1 ,2\n\"10\", 2 ,3\n")
            .unwrap();
        assert!(close(&t.time, &[0.0, 0.01]));
        assert!(close(t.column("p_a").unwrap(), &[1e5, 2e5]));
        assert_eq!(t.column("x").unwrap(), [2.0, 3.0]);
    }

    #[test]
    fn unknown_header_unit_names_the_column_and_lists_known_units() {
        let msg = data_err(read("t,x [furlong]\n0,1\n"));
        assert!(
            msg.starts_with("file.csv: column 'x' has unknown unit 'furlong'"),
            "{msg}"
        );
        assert!(msg.contains("known units: ") && msg.contains("mm") && msg.contains("bar"));
        assert!(msg.contains("--map x=x:UNIT"), "{msg}");
        // Not an error for a column that is not kept, nor when --map gives the unit.
        let keep = ReadOptions {
            keep: Some(vec!["y".into()]),
            ..ReadOptions::default()
        };
        assert!(read_with("t,x [furlong],y\n0,1,2\n", &keep).is_ok());
        let t = read_with("t,x [furlong]\n0,1\n", &maps(&["x=x:mm"])).unwrap();
        assert_eq!(t.column("x").unwrap(), [1e-3]);
    }

    #[test]
    fn a_map_renames_a_column_and_sets_or_overrides_its_unit() {
        let text = "EXP_Time;EXP_PosFb;EXP_Pressure_A\n0;12,5;1\n0,001;13;2\n";
        let t = read_with(text, &maps(&["x=EXP_PosFb:mm", "p_a=EXP_Pressure_A:bar"])).unwrap();
        assert!(close(&t.time, &[0.0, 0.001]));
        assert!(close(t.column("x").unwrap(), &[0.0125, 0.013]));
        assert!(close(t.column("p_a").unwrap(), &[1e5, 2e5]));
        assert_eq!(
            t.column("EXP_PosFb"),
            None,
            "stored under the model name only"
        );
        assert_eq!(t.units["x"].unwrap().symbol, "mm");
        assert_eq!(t.columns.keys().collect::<Vec<_>>(), ["x", "p_a"]);
        // Override a header unit; name a column by its full header text.
        let t = read_with("t,pos [m]\n0,2\n", &maps(&["x=pos [m]:mm"])).unwrap();
        assert_eq!(t.column("x").unwrap(), [2e-3]);
        // A map wins over a file column of the same name.
        let t = read_with("t,x,pos\n0,1,2\n", &maps(&["x=pos"])).unwrap();
        assert_eq!(t.column("x").unwrap(), [2.0]);
        assert_eq!(t.len(), 1);
        // A map can name the time column.
        let t = read_with("Zeit,x\n0,1\n5,2\n", &maps(&["t=Zeit:ms"])).unwrap();
        assert!(close(&t.time, &[0.0, 0.005]));
        assert_eq!(t.columns.keys().collect::<Vec<_>>(), ["x"]);
    }

    #[test]
    fn a_map_to_an_absent_column_suggests_one() {
        let msg = data_err(read_with("t,EXP_PosFb\n0,1\n", &maps(&["x=EXP_PosFB"])));
        assert!(
            msg.starts_with("file.csv: --map x=EXP_PosFB: no column 'EXP_PosFB'"),
            "{msg}"
        );
        assert!(msg.contains("did you mean 'EXP_PosFb'?"), "{msg}");
        assert!(msg.contains("columns: t, EXP_PosFb"), "{msg}");
        let msg = data_err(read_with("t,a,b\n0,1,2\n", &maps(&["x=a", "x=b"])));
        assert!(msg.contains("'x' is mapped twice"), "{msg}");
    }

    #[test]
    fn column_map_specs_parse_or_explain() {
        let m: ColumnMap = "x=EXP_PosFb:mm".parse().unwrap();
        assert_eq!(
            m,
            ColumnMap {
                name: "x".into(),
                column: "EXP_PosFb".into(),
                unit: Some("mm".into())
            }
        );
        assert_eq!(m.to_string(), "x=EXP_PosFb:mm");
        let m: ColumnMap = " v = speed [mm/s] ".parse().unwrap();
        assert_eq!(
            (m.name.as_str(), m.column.as_str(), m.unit),
            ("v", "speed [mm/s]", None)
        );
        let m: ColumnMap = "v=speed:mm/s".parse().unwrap();
        assert_eq!(m.unit.as_deref(), Some("mm/s"));
        for (spec, why) in [
            ("x", "no '='"),
            ("=col", "NAME is empty"),
            ("x=", "COLUMN is empty"),
            ("x=:mm", "COLUMN is empty"),
            ("x=col:", "UNIT is empty"),
        ] {
            let Err(Error::Usage(msg)) = spec.parse::<ColumnMap>() else {
                panic!("{spec} should fail");
            };
            assert!(msg.starts_with(&format!("--map {spec}: {why}")), "{msg}");
            assert!(
                msg.contains("expected NAME=COLUMN or NAME=COLUMN:UNIT"),
                "{msg}"
            );
        }
        let Err(Error::Usage(msg)) = "x=col:furlong".parse::<ColumnMap>() else {
            panic!("an unknown unit should fail");
        };
        assert!(
            msg.contains("unknown unit 'furlong' (known units: %, m, mm"),
            "{msg}"
        );
    }

    #[test]
    fn the_time_column_is_found_by_name_or_is_the_first() {
        let t = read("pos,EXP_Time\n1,0\n2,1\n").unwrap();
        assert_eq!(t.time, [0.0, 1.0]);
        assert_eq!(t.columns.keys().collect::<Vec<_>>(), ["pos"]);
        let t = read("x,Time [ms],run_time\n1,0,5\n2,1,6\n").unwrap();
        assert_eq!(t.time, [0.0, 0.001], "'time' beats a name ending in time");
        assert_eq!(t.column("run_time").unwrap(), [5.0, 6.0]);
        let t = read("x,T\n1,0\n2,1\n").unwrap();
        assert_eq!(t.time, [0.0, 1.0]);
        let t = read("stamp,x\n3,1\n4,2\n").unwrap();
        assert_eq!(t.time, [3.0, 4.0]);
        assert_eq!(t.columns.keys().collect::<Vec<_>>(), ["x"]);
        let msg = data_err(read("t [mm],x\n0,1\n"));
        assert!(
            msg.contains("time column 't' has unit mm; expected s or ms"),
            "{msg}"
        );
    }

    #[test]
    fn time_must_increase_strictly() {
        let msg = data_err(read("t,x\n0,1\n0.001,1\n0.001,2\n"));
        assert_eq!(
            msg,
            "file.csv: row 4: time 0.001 s is not after the previous 0.001 s"
        );
        let mut text = String::from("t;x\n");
        for i in 0..118 {
            text.push_str(&format!("{};0\n", i as f64 / 1000.0));
        }
        text.push_str("0,120;0\n0,119;0\n");
        let msg = data_err(read(&text));
        assert_eq!(
            msg,
            "file.csv: row 121: time 0.119 s is not after the previous 0.12 s"
        );
    }

    #[test]
    fn bad_cells_name_row_and_column() {
        let msg = data_err(read("t,pa\n0,1\n1,abc\n"));
        assert_eq!(
            msg,
            "file.csv: row 3, column 'pa': cannot read 'abc' as a number"
        );
        let msg = data_err(read("t,pa\n0,1\n1,\n"));
        assert_eq!(
            msg,
            "file.csv: row 3, column 'pa': empty cell, expected a number"
        );
        let msg = data_err(read("t,pa\n0,NaN\n"));
        assert_eq!(msg, "file.csv: row 2, column 'pa': 'NaN' is NaN");
        let msg = data_err(read("t,pa\n0,-inf\n"));
        assert_eq!(msg, "file.csv: row 2, column 'pa': '-inf' is not finite");
        let msg = data_err(read("t,pa [bar]\n0,1e305\n"));
        assert!(msg.ends_with("'1e305' is not finite"), "{msg}");
        let msg = data_err(read("t,pa\nx,1\n"));
        assert_eq!(
            msg,
            "file.csv: row 2, column 't': cannot read 'x' as a number"
        );
        // Cells of columns that are not kept are not read.
        let keep = ReadOptions {
            keep: Some(vec!["pa".into(), "absent".into()]),
            ..ReadOptions::default()
        };
        let t = read_with("t,pa,note\n0,1,start\n1,2,\n", &keep).unwrap();
        assert_eq!(t.columns.keys().collect::<Vec<_>>(), ["pa"]);
    }

    #[test]
    fn ragged_rows_are_errors_but_blank_lines_and_trailing_separators_are_not() {
        let msg = data_err(read("t,x\n0,1\n1,2,3\n"));
        assert_eq!(
            msg,
            "file.csv: row 3: 3 fields, expected 2 as in the header"
        );
        let msg = data_err(read("t,x,y\n0,1,2\n1,2\n"));
        assert!(
            msg.starts_with("file.csv: row 3: 2 fields, expected 3"),
            "{msg}"
        );
        let t = read("t,x\n0,1\n1,2\n\n\n  \n").unwrap();
        assert_eq!(t.len(), 2);
        let t = read("t;x;\n0;1;\n1;2\n;;\n").unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t.column("x").unwrap(), [1.0, 2.0]);
        // Blank lines count in row numbers.
        let msg = data_err(read("t,x\n\n0,1\n1,a\n"));
        assert!(msg.starts_with("file.csv: row 4,"), "{msg}");
    }

    #[test]
    fn empty_header_only_binary_and_one_column_files_are_explained() {
        assert_eq!(data_err(read("")), "file.csv: empty file");
        assert_eq!(data_err(read("\u{feff}\n \r\n")), "file.csv: empty file");
        assert_eq!(data_err(read("t,x\n")), "file.csv: no data rows");
        assert_eq!(data_err(read("t,x\n\n\n")), "file.csv: no data rows");
        for bytes in [
            &b"PK\x03\x04\x00\x00binary"[..],
            b"t,x\n0,\xff\xfe\n",
            b"\xff\xfet\x00,\x00x\x00",
        ] {
            let msg = data_err(read_table_from(bytes, "file.csv", &ReadOptions::default()));
            assert!(msg.starts_with("file.csv: not a text CSV file"), "{msg}");
        }
        let msg = data_err(read("t x y\n0 1 2\n"));
        assert_eq!(
            msg,
            "file.csv: found one column; expected comma, semicolon or tab separated values"
        );
        assert!(data_err(read("t\n0;1\n")).contains("found one column"));
        // A genuine single column is only time.
        let t = read("t\n0\n1\n").unwrap();
        assert_eq!((t.len(), t.columns.len()), (2, 0));
    }

    #[test]
    fn a_character_cut_at_the_text_check_limit_is_text() {
        let name = format!("{}µ", "a".repeat(TEXT_CHECK_BYTES - 3));
        let text = format!("t,{name}\n0,1\n");
        assert_eq!(text.as_bytes()[TEXT_CHECK_BYTES - 1], 0xC2);
        let t = read(&text).unwrap();
        assert_eq!(t.column(&name).unwrap(), [1.0]);
    }

    /// A reader that hands out one byte per call, then optionally fails.
    struct Trickle<'a> {
        bytes: &'a [u8],
        fail_at_end: bool,
    }

    impl Read for Trickle<'_> {
        fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
            match self.bytes.split_first() {
                Some((&b, rest)) if !buf.is_empty() => {
                    buf[0] = b;
                    self.bytes = rest;
                    Ok(1)
                }
                _ if self.fail_at_end => Err(io::Error::other("device gone")),
                _ => Ok(0),
            }
        }
    }

    #[test]
    fn streams_from_a_slow_reader_and_reports_read_failures() {
        let mut text = String::from("time [ms];x [mm];unused\n");
        for i in 0..20_000 {
            text.push_str(&format!("{i};{},5;text\n", i % 7));
        }
        let opts = ReadOptions {
            keep: Some(vec!["x".into()]),
            ..ReadOptions::default()
        };
        let reader = Trickle {
            bytes: text.as_bytes(),
            fail_at_end: false,
        };
        let t = read_table_from(reader, "slow.csv", &opts).unwrap();
        assert_eq!(t.len(), 20_000);
        assert!((t.time[19_999] - 19.999).abs() < 1e-12);
        assert!((t.column("x").unwrap()[3] - 3.5e-3).abs() < 1e-15);
        let reader = Trickle {
            bytes: text.as_bytes(),
            fail_at_end: true,
        };
        match read_table_from(reader, "slow.csv", &opts) {
            Err(Error::Load(msg)) => assert_eq!(msg, "slow.csv: cannot read: device gone"),
            other => panic!("expected a load error, got {other:?}"),
        }
    }

    #[test]
    fn require_lists_columns_and_suggests_a_map() {
        let t = read("t,x_cmd,p_a\n0,1,2\n").unwrap();
        assert!(t.require(&["x_cmd", "p_a"]).is_ok());
        let Err(Error::Data(msg)) = t.require(&["x_cmd", "pa"]) else {
            panic!("pa is missing");
        };
        assert_eq!(
            msg,
            "file.csv: missing column 'pa' (columns: t, x_cmd, p_a; did you mean 'p_a'?); use --map pa=COLUMN"
        );
        let Err(Error::Data(msg)) = t.require(&["zzzzzz", "pb"]) else {
            panic!("both are missing");
        };
        assert_eq!(
            msg,
            "file.csv: missing column 'zzzzzz' (columns: t, x_cmd, p_a); use --map zzzzzz=COLUMN (also missing: 'pb')"
        );
    }

    #[test]
    fn a_huge_line_is_refused_after_a_megabyte_not_read_whole() {
        // 4 GiB of digits after a header and one row, produced lazily: the reader must
        // stop at the line limit (it would take minutes and gigabytes otherwise).
        let endless = io::repeat(b'7').take(4 << 30);
        let text = io::Cursor::new(b"t,x\n0,1\n".to_vec()).chain(endless);
        let err = data_err(read_table_from(text, "big.csv", &ReadOptions::default()));
        assert_eq!(
            err,
            "big.csv: row 3: a line longer than 1 MiB; not a CSV data file (one row per line)"
        );
    }

    #[test]
    fn a_missing_file_is_a_load_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("file.csv");
        match read_table(&path, &ReadOptions::default()) {
            Err(Error::Load(msg)) => {
                assert!(
                    msg.starts_with(&format!("{}: cannot open: ", path.display())),
                    "{msg}"
                )
            }
            other => panic!("expected a load error, got {other:?}"),
        }
    }

    #[test]
    fn write_then_read_round_trips_exactly() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        let time = [0.0, 1e-3, 0.1 + 0.2, 31.0];
        let x = [1e-9, -2.5e-300, 123456789.123, 1e20];
        let p = [1e7, 0.0, -0.0, 6894.757293168361];
        write_table(&path, &["x", "p a,b"], &time, &[&x, &p]).unwrap();
        let text = fs::read_to_string(&path).unwrap();
        assert!(
            text.starts_with("t,x,\"p a,b\"\n0,1e-9,10000000\n"),
            "{text}"
        );
        let t = read_table(&path, &ReadOptions::default()).unwrap();
        assert_eq!(t.time, time);
        assert_eq!(t.column("x").unwrap(), x);
        assert_eq!(t.column("p a,b").unwrap(), p);
        assert_eq!(
            fs::read_dir(dir.path()).unwrap().count(),
            1,
            "no temp file left"
        );
    }

    #[test]
    fn write_checks_column_lengths_before_touching_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        fs::write(&path, "old").unwrap();
        let err = write_table(&path, &["x"], &[0.0, 1.0], &[&[1.0]]).unwrap_err();
        assert!(err
            .to_string()
            .contains("column 'x' has 1 values for 2 time points"));
        let err = write_table(&path, &["x", "y"], &[0.0], &[&[1.0]]).unwrap_err();
        assert!(err.to_string().contains("2 column names for 1 columns"));
        assert_eq!(fs::read_to_string(&path).unwrap(), "old");
    }

    #[test]
    fn write_into_a_missing_directory_fails_and_creates_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("no_such_dir");
        let path = missing.join("out.csv");
        match write_table(&path, &["x"], &[0.0], &[&[1.0]]) {
            Err(Error::Load(msg)) => assert!(msg.contains("cannot write"), "{msg}"),
            other => panic!("expected a load error, got {other:?}"),
        }
        assert!(atomic_write(&path, b"{}").is_err());
        assert!(!missing.exists());
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn a_failed_write_leaves_the_existing_file_untouched() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("result.json");
        fs::write(&path, "old content").unwrap();
        let err = atomic_write_with(&path, |w| {
            w.write_all(b"half of the new")?;
            Err(io::Error::other("disk full"))
        })
        .unwrap_err();
        assert_eq!(
            err,
            Error::Load(format!("{}: cannot write: disk full", path.display()))
        );
        assert_eq!(fs::read_to_string(&path).unwrap(), "old content");
        assert_eq!(
            fs::read_dir(dir.path()).unwrap().count(),
            1,
            "temp file removed"
        );
        // The rename itself failing: the target is a directory.
        let sub = dir.path().join("sub");
        fs::create_dir(&sub).unwrap();
        fs::write(sub.join("keep"), "x").unwrap();
        assert!(atomic_write(&sub, b"data").is_err());
        assert_eq!(fs::read_to_string(sub.join("keep")).unwrap(), "x");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 2);
    }

    #[test]
    fn a_successful_write_replaces_the_content() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("result.json");
        fs::write(&path, "a much longer old content").unwrap();
        atomic_write(&path, b"{}").unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), "{}");
        write_table(&path, &["x"], &[0.0], &[&[2.0]]).unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), "t,x\n0,2\n");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn reads_the_real_bench_file() {
        let shared = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared");
        let path = shared.join("data/eha_bench/exp_data_1_1.csv");
        if !shared.exists() || !path.exists() {
            println!("skipped: bench data not found at {}", path.display());
            return;
        }
        let opts = ReadOptions {
            maps: [
                "x=EXP_PosFb:mm",
                "x_ref=EXP_PosRef:mm",
                "p_a=EXP_Pressure_A:bar",
                "v=EXP_Speed:mm/s",
            ]
            .iter()
            .map(|s| s.parse().unwrap())
            .collect(),
            keep: Some(["x", "x_ref", "p_a", "v"].map(String::from).to_vec()),
        };
        let t = read_table(&path, &opts).unwrap();
        t.require(&["x", "x_ref", "p_a", "v"]).unwrap();
        assert_eq!(t.columns.len(), 4);
        assert_eq!(t.len(), 31_000);
        assert_eq!(t.time[0], 0.0);
        assert!((t.time[t.len() - 1] - 30.999).abs() < 1e-9);
        let dt = (t.time[t.len() - 1] - t.time[0]) / (t.len() - 1) as f64;
        assert!((dt - 1e-3).abs() < 1e-9, "1 kHz, got dt = {dt}");
        let range = |name: &str| {
            let c = t.column(name).unwrap();
            let lo = c.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = c.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            (lo, hi)
        };
        let (lo, hi) = range("x");
        assert!(
            lo > -0.005 && (0.005..0.1).contains(&hi),
            "position {lo}..{hi} m"
        );
        let (_, p_hi) = range("p_a");
        assert!((1e4..5e7).contains(&p_hi), "pressure up to {p_hi} Pa");
        assert_eq!(t.units["x"].unwrap().symbol, "mm");
    }
}
