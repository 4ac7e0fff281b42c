//! A small table value and its three renderings (aligned text, Markdown, CSV),
//! pure string work so that the command line and the bindings print the same.

use super::thesis::Value;
use std::fmt::Write as _;

/// One cell.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// Our number.
    Num(f64),
    /// A number as the thesis prints it.
    Thesis(Value),
    /// Free text.
    Text(String),
    /// Nothing (e.g. a row the thesis does not print).
    Empty,
}

impl Cell {
    /// The number of a [`Cell::Num`] or of a numeric [`Cell::Thesis`].
    pub fn num(&self) -> Option<f64> {
        match self {
            Cell::Num(x) => Some(*x),
            Cell::Thesis(v) => v.num(),
            _ => None,
        }
    }

    fn display(&self) -> String {
        match self {
            Cell::Num(x) => fmt_num(*x),
            Cell::Thesis(v) => v.to_string(),
            Cell::Text(s) => s.clone(),
            Cell::Empty => String::new(),
        }
    }

    fn csv(&self) -> String {
        match self {
            Cell::Num(x) if x.is_finite() => format!("{x:.6}"),
            Cell::Num(_) => "NaN".into(),
            Cell::Thesis(v) => v.to_string(),
            Cell::Text(s) => csv_quote(s),
            Cell::Empty => String::new(),
        }
    }
}

/// A number as the tables print it: three decimals as the thesis does, fewer for
/// large values and four for values under 0.01.
pub fn fmt_num(x: f64) -> String {
    if !x.is_finite() {
        return "NaN".into();
    }
    let a = x.abs();
    let s = if a >= 1000.0 {
        format!("{x:.0}")
    } else if a >= 100.0 {
        format!("{x:.1}")
    } else if a >= 10.0 {
        format!("{x:.2}")
    } else if a >= 0.01 || a == 0.0 {
        format!("{x:.3}")
    } else {
        format!("{x:.4}")
    };
    // "-0.000" reads as a sign where there is none
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') { s[1..].to_string() } else { s }
}

fn csv_quote(s: &str) -> String {
    if s.contains([',', '"', '\n']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

/// One row: an optional group (a block of the thesis' Table 8.8), a label, cells.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Block the row belongs to, if the table has blocks.
    pub group: Option<String>,
    /// Row label (the thesis' wording where it has one).
    pub label: String,
    /// One cell per column after the label.
    pub cells: Vec<Cell>,
}

/// A regenerated table.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// File stem for the CSV and Markdown files, e.g. `table-8.1-case-I-uog`.
    pub id: String,
    /// The thesis' table number this one regenerates, if any.
    pub thesis_number: Option<String>,
    /// Title line.
    pub title: String,
    /// Header of the label column.
    pub label_header: String,
    /// Headers of the other columns.
    pub columns: Vec<String>,
    /// The rows.
    pub rows: Vec<Row>,
    /// Notes printed under the table.
    pub notes: Vec<String>,
}

impl Table {
    /// The row with this label (first match, any group).
    pub fn row(&self, label: &str) -> Option<&Row> {
        self.rows.iter().find(|r| r.label == label)
    }

    /// The cell at row `label` (in `group` if given) and column `column`.
    pub fn cell(&self, group: Option<&str>, label: &str, column: &str) -> Option<&Cell> {
        let c = self.columns.iter().position(|h| h == column)?;
        self.rows
            .iter()
            .find(|r| r.label == label && (group.is_none() || r.group.as_deref() == group))
            .and_then(|r| r.cells.get(c))
    }

    /// Aligned plain text for a terminal.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(out, "{}", self.title);
        let label_w = self
            .rows
            .iter()
            .map(|r| r.label.chars().count())
            .chain([self.label_header.chars().count()])
            .max();
        let label_w = label_w.unwrap_or(0);
        let cells: Vec<Vec<String>> =
            self.rows.iter().map(|r| r.cells.iter().map(Cell::display).collect()).collect();
        let widths: Vec<usize> = (0..self.columns.len())
            .map(|c| {
                cells
                    .iter()
                    .filter_map(|r| r.get(c).map(|s| s.chars().count()))
                    .chain([self.columns[c].chars().count()])
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        let line = |label: &str, vals: &[String]| {
            let mut s = format!("  {label:<label_w$}");
            for (c, w) in widths.iter().enumerate() {
                let v = vals.get(c).map_or("", String::as_str);
                let _ = write!(s, "  {v:>w$}");
            }
            s.trim_end().to_string()
        };
        let _ = writeln!(out, "{}", line(&self.label_header, &self.columns));
        let mut group: Option<&str> = None;
        for (r, vals) in self.rows.iter().zip(&cells) {
            if r.group.as_deref() != group {
                group = r.group.as_deref();
                if let Some(g) = group {
                    let _ = writeln!(out, "  -- {g}");
                }
            }
            let _ = writeln!(out, "{}", line(&r.label, vals));
        }
        for n in &self.notes {
            let _ = writeln!(out, "  note: {n}");
        }
        out
    }

    /// GitHub-flavoured Markdown.
    pub fn to_markdown(&self) -> String {
        let esc = |s: &str| s.replace('|', "\\|");
        let mut out = format!("### {}\n\n", esc(&self.title));
        let _ = write!(out, "| {} |", esc(&self.label_header));
        for h in &self.columns {
            let _ = write!(out, " {} |", esc(h));
        }
        out.push_str("\n|---|");
        for _ in &self.columns {
            out.push_str("---:|");
        }
        out.push('\n');
        let mut group: Option<&str> = None;
        for r in &self.rows {
            if r.group.as_deref() != group {
                group = r.group.as_deref();
                if let Some(g) = group {
                    let _ = write!(out, "| **{}** |", esc(g));
                    for _ in &self.columns {
                        out.push_str(" |");
                    }
                    out.push('\n');
                }
            }
            let _ = write!(out, "| {} |", esc(&r.label));
            for c in 0..self.columns.len() {
                let v = r.cells.get(c).map(Cell::display).unwrap_or_default();
                let _ = write!(out, " {} |", esc(&v));
            }
            out.push('\n');
        }
        if !self.notes.is_empty() {
            out.push('\n');
            for n in &self.notes {
                let _ = writeln!(out, "- {}", esc(n));
            }
        }
        out
    }

    /// CSV: a `group` column when the table has blocks, the label, then the
    /// columns; numbers with six decimals, the thesis' values as printed.
    pub fn to_csv(&self) -> String {
        let grouped = self.rows.iter().any(|r| r.group.is_some());
        let mut out = String::new();
        let mut header: Vec<String> = Vec::new();
        if grouped {
            header.push("group".into());
        }
        header.push(csv_quote(&self.label_header));
        header.extend(self.columns.iter().map(|c| csv_quote(c)));
        let _ = writeln!(out, "{}", header.join(","));
        for r in &self.rows {
            let mut f: Vec<String> = Vec::new();
            if grouped {
                f.push(csv_quote(r.group.as_deref().unwrap_or("")));
            }
            f.push(csv_quote(&r.label));
            for c in 0..self.columns.len() {
                f.push(r.cells.get(c).map(Cell::csv).unwrap_or_default());
            }
            let _ = writeln!(out, "{}", f.join(","));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Table {
        Table {
            id: "t".into(),
            thesis_number: Some("8.1".into()),
            title: "TABLE 8.1 test".into(),
            label_header: "Time [s]".into(),
            columns: vec!["5".into(), "thesis".into()],
            rows: vec![
                Row {
                    group: None,
                    label: "v in x-axis [m/s]".into(),
                    cells: vec![Cell::Num(-0.0121), Cell::Thesis(Value::Num(-0.012))],
                },
                Row {
                    group: None,
                    label: "Δs [m]".into(),
                    cells: vec![Cell::Num(1234.5), Cell::Thesis(Value::Above(999.0))],
                },
            ],
            notes: vec!["a, \"quoted\" note".into()],
        }
    }

    #[test]
    fn renders_all_three_formats() {
        let t = sample();
        let text = t.to_text();
        assert!(text.contains("v in x-axis [m/s]") && text.contains("-0.012") && text.contains(">999"));
        let md = t.to_markdown();
        assert!(md.contains("| Time [s] | 5 | thesis |") && md.contains("|---|---:|---:|"), "{md}");
        let csv = t.to_csv();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], "Time [s],5,thesis");
        assert_eq!(lines[1], "v in x-axis [m/s],-0.012100,-0.012");
        assert_eq!(lines[2], "Δs [m],1234.500000,>999");
        assert_eq!(t.cell(None, "Δs [m]", "5").and_then(Cell::num), Some(1234.5));
    }

    #[test]
    fn number_format() {
        assert_eq!(fmt_num(-0.0001), "-0.0001");
        assert_eq!(fmt_num(-0.00001), "0.0000");
        assert_eq!(fmt_num(0.0), "0.000");
        assert_eq!(fmt_num(12.3456), "12.35");
        assert_eq!(fmt_num(-961.04), "-961.0");
        assert_eq!(fmt_num(45_923.4), "45923");
        assert_eq!(fmt_num(f64::NAN), "NaN");
    }
}
