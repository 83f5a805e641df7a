//! A small CSV writer (RFC 4180 quoting, '\n' line ends) whose numbers round-trip.
//!
//! Numbers are written in Rust's shortest representation that parses back to the same
//! `f64` bit pattern (plain decimal for 1e-4 <= |v| < 1e15, otherwise exponent form such
//! as `1.5e-7`). Non-finite values are written `NaN`, `inf`, `-inf`, which Rust, Python
//! and numpy all parse.
//!
//! ```
//! use flutter_analysis::report::csv::CsvWriter;
//! let mut w = CsvWriter::new(&[("q", "Pa"), ("zeta", ""), ("note", "")]);
//! w.push_row(&[1500.0, 0.0123]).unwrap_err(); // wrong length: 3 columns
//! w.push_numbers(&[1500.0, 0.0123], &["run, 1"]).unwrap();
//! assert_eq!(w.finish(), "q [Pa],zeta,note\n1500,0.0123,\"run, 1\"\n");
//! ```

use super::ReportError;

/// One cell of a CSV row.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// A number, written with round-trip precision.
    Num(f64),
    /// Text, quoted when needed.
    Text(String),
    /// An empty cell.
    Empty,
}

/// Format an `f64` so that parsing it back gives exactly the same value.
pub fn format_f64(v: f64) -> String {
    if v.is_nan() {
        return "NaN".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let a = v.abs();
    if v == 0.0 || (1e-4..1e15).contains(&a) {
        // Display is the shortest round-trip decimal; keep the sign of -0.
        if v == 0.0 && v.is_sign_negative() {
            "-0".into()
        } else {
            format!("{v}")
        }
    } else {
        format!("{v:e}")
    }
}

/// Quote a text cell if it contains a comma, quote, line break or edge whitespace.
pub fn quote(s: &str) -> String {
    let needs = s.contains([',', '"', '\n', '\r'])
        || s.starts_with(char::is_whitespace)
        || s.ends_with(char::is_whitespace);
    if needs {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Builds a CSV table in memory; [`CsvWriter::finish`] returns the text.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvWriter {
    columns: usize,
    text: String,
}

impl CsvWriter {
    /// New table with columns given as (name, unit); the header cell is `name [unit]`,
    /// or just `name` when the unit is empty.
    pub fn new(columns: &[(&str, &str)]) -> Self {
        let header: Vec<String> = columns
            .iter()
            .map(|(n, u)| {
                if u.is_empty() {
                    quote(n)
                } else {
                    quote(&format!("{n} [{u}]"))
                }
            })
            .collect();
        let mut text = header.join(",");
        text.push('\n');
        CsvWriter {
            columns: columns.len(),
            text,
        }
    }

    /// Number of columns.
    pub fn columns(&self) -> usize {
        self.columns
    }

    /// Append a row of numbers; its length must equal the number of columns.
    pub fn push_row(&mut self, values: &[f64]) -> Result<(), ReportError> {
        self.check(values.len())?;
        let cells: Vec<String> = values.iter().map(|&v| format_f64(v)).collect();
        self.line(&cells);
        Ok(())
    }

    /// Append a row of numbers followed by text cells (e.g. a run id or a flag).
    pub fn push_numbers(&mut self, values: &[f64], texts: &[&str]) -> Result<(), ReportError> {
        self.check(values.len() + texts.len())?;
        let mut cells: Vec<String> = values.iter().map(|&v| format_f64(v)).collect();
        cells.extend(texts.iter().map(|t| quote(t)));
        self.line(&cells);
        Ok(())
    }

    /// Append a row of mixed cells.
    pub fn push_cells(&mut self, cells: &[Cell]) -> Result<(), ReportError> {
        self.check(cells.len())?;
        let cells: Vec<String> = cells
            .iter()
            .map(|c| match c {
                Cell::Num(v) => format_f64(*v),
                Cell::Text(t) => quote(t),
                Cell::Empty => String::new(),
            })
            .collect();
        self.line(&cells);
        Ok(())
    }

    /// The CSV text.
    pub fn finish(self) -> String {
        self.text
    }

    fn check(&self, n: usize) -> Result<(), ReportError> {
        if n == self.columns {
            Ok(())
        } else {
            Err(ReportError::ShapeMismatch {
                what: "CSV row cells".into(),
                expected: self.columns,
                found: n,
            })
        }
    }

    fn line(&mut self, cells: &[String]) {
        self.text.push_str(&cells.join(","));
        self.text.push('\n');
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Minimal RFC 4180 reader for the tests.
    fn parse(text: &str) -> Vec<Vec<String>> {
        let mut rows = Vec::new();
        let mut row = Vec::new();
        let mut cell = String::new();
        let mut quoted = false;
        let mut chars = text.chars().peekable();
        while let Some(c) = chars.next() {
            if quoted {
                if c == '"' {
                    if chars.peek() == Some(&'"') {
                        cell.push('"');
                        chars.next();
                    } else {
                        quoted = false;
                    }
                } else {
                    cell.push(c);
                }
            } else {
                match c {
                    '"' => quoted = true,
                    ',' => row.push(std::mem::take(&mut cell)),
                    '\n' => {
                        row.push(std::mem::take(&mut cell));
                        rows.push(std::mem::take(&mut row));
                    }
                    c => cell.push(c),
                }
            }
        }
        rows
    }

    /// Deterministic xorshift for test data (no dependencies).
    fn xorshift(state: &mut u64) -> u64 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        *state
    }

    /// Exact round trip: every value parses back to the same bit pattern (tolerance 0).
    #[test]
    fn f64_round_trips_exactly() {
        let mut vals = vec![
            0.0,
            -0.0,
            1.0,
            0.1,
            1.0 / 3.0,
            -2.5e-7,
            6.02214076e23,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::MIN,
            1e15,
            9.999999999999999e14,
            1e-4,
            9.99999e-5,
            std::f64::consts::PI,
        ];
        let mut s = 0x9E3779B97F4A7C15u64;
        while vals.len() < 20_000 {
            let v = f64::from_bits(xorshift(&mut s));
            if v.is_finite() {
                vals.push(v);
            }
        }
        let mut w = CsvWriter::new(&[("v", "1")]);
        for &v in &vals {
            w.push_row(&[v]).unwrap();
        }
        let text = w.finish();
        let rows = parse(&text);
        assert_eq!(rows[0], vec!["v [1]".to_string()]);
        assert_eq!(rows.len(), vals.len() + 1);
        for (r, &v) in rows[1..].iter().zip(&vals) {
            let back: f64 = r[0].parse().unwrap();
            assert_eq!(back.to_bits(), v.to_bits(), "{} -> {}", v, r[0]);
        }
        println!(
            "{} values round-tripped bit-exactly; e.g. 0.1 -> {}, 5e-324 -> {}",
            vals.len(),
            format_f64(0.1),
            format_f64(5e-324)
        );
        for (v, s) in [
            (f64::NAN, "NaN"),
            (f64::INFINITY, "inf"),
            (f64::NEG_INFINITY, "-inf"),
        ] {
            assert_eq!(format_f64(v), s);
            let back: f64 = s.parse().unwrap();
            assert!(back.to_bits() == v.to_bits() || (v.is_nan() && back.is_nan()));
        }
    }

    #[test]
    fn text_is_quoted_and_row_length_checked() {
        let mut w = CsvWriter::new(&[("run", ""), ("Q", "kPa"), ("comment, free", "")]);
        w.push_cells(&[
            Cell::Text("a\"b".into()),
            Cell::Num(12.5),
            Cell::Text("line1\nline2, end".into()),
        ])
        .unwrap();
        w.push_cells(&[Cell::Empty, Cell::Num(-0.0), Cell::Text(" pad ".into())])
            .unwrap();
        assert_eq!(
            w.push_row(&[1.0]),
            Err(ReportError::ShapeMismatch {
                what: "CSV row cells".into(),
                expected: 3,
                found: 1
            })
        );
        let text = w.finish();
        println!("{text}");
        let rows = parse(&text);
        assert_eq!(rows[0], vec!["run", "Q [kPa]", "comment, free"]);
        assert_eq!(rows[1], vec!["a\"b", "12.5", "line1\nline2, end"]);
        assert_eq!(rows[2], vec!["", "-0", " pad "]);
    }
}
