//! Markdown tables (GitHub-flavoured) from rows of text cells.

/// How a column's cells align, as the rule under the header says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Align {
    /// `---`: the reader's default, left.
    Default,
    /// `---:`, for numbers.
    Right,
}

/// The rule under the header, and with it how the cells are spaced: the
/// two forms the reports and `bunkerlab models` have always been written
/// in, kept so that their committed text does not change.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rule<'a> {
    /// `| --- | --- |`: no alignment; every cell, empty or not, has a space
    /// on each side.
    Plain,
    /// `|---|---:|`: one [`Align`] per column; an empty cell is a single
    /// space.
    Aligned(&'a [Align]),
}

/// The header, the rule and one line per row, without a line break after
/// the last. A `|` in a cell is escaped and a line break becomes a space,
/// so that no cell breaks the table.
pub fn table<S: AsRef<str>>(header: &[S], rows: &[Vec<String>], rule: Rule) -> String {
    let rule_line = match rule {
        Rule::Plain => format!("|{}", " --- |".repeat(header.len())),
        Rule::Aligned(aligns) => {
            debug_assert_eq!(aligns.len(), header.len(), "one alignment per column");
            let marks: String = aligns
                .iter()
                .map(|align| match align {
                    Align::Default => "---|",
                    Align::Right => "---:|",
                })
                .collect();
            format!("|{marks}")
        }
    };
    [row(header, rule), rule_line]
        .into_iter()
        .chain(rows.iter().map(|cells| row(cells, rule)))
        .collect::<Vec<_>>()
        .join("\n")
}

fn row<S: AsRef<str>>(cells: &[S], rule: Rule) -> String {
    let mut line = String::from("|");
    for cell in cells {
        let cell = cell.as_ref().replace('|', "\\|").replace('\n', " ");
        if cell.is_empty() && matches!(rule, Rule::Aligned(_)) {
            line.push_str(" |");
        } else {
            line.push_str(&format!(" {cell} |"));
        }
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plain_table_pads_every_cell_and_escapes_pipes_and_line_breaks() {
        let rows = vec![
            vec!["x|y".to_string(), "1\n[0, 2]".to_string()],
            vec!["z".to_string(), String::new()],
        ];
        assert_eq!(
            table(&["a", "b"], &rows, Rule::Plain),
            "| a | b |\n| --- | --- |\n| x\\|y | 1 [0, 2] |\n| z |  |"
        );
    }

    #[test]
    fn an_aligned_table_marks_each_column_and_writes_empty_cells_as_one_space() {
        let rows = vec![
            vec![
                "ppo-cl".to_string(),
                "0.250".to_string(),
                "rising".to_string(),
            ],
            vec![
                "greedy-high".to_string(),
                "0.125".to_string(),
                String::new(),
            ],
        ];
        assert_eq!(
            table(
                &["agent", "overflow rate", "returns"],
                &rows,
                Rule::Aligned(&[Align::Default, Align::Right, Align::Default]),
            ),
            "| agent | overflow rate | returns |\n|---|---:|---|\n| ppo-cl | 0.250 | rising |\n| greedy-high | 0.125 | |"
        );
    }
}
