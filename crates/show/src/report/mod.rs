//! A report builder: sections, paragraphs, figures and tables, written as one self-contained
//! HTML file (figures inlined as base64 PNG data URIs, inline CSS) and as Markdown with the
//! figures as PNG files beside it.
//!
//! Conventions a reader (and a headless-browser check) can rely on: every figure is an `<img>`
//! with an `id` and an `alt`; every table has an `id`, a `<thead>` and a `<tbody>`; a column
//! whose header mentions "paper" holds the published value and is set apart in grey italics
//! beside ours; the seed and the command line that made the report are at the top.

mod html;
mod markdown;

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::fsutil::write_atomic;
use crate::image::Image;

/// A figure: a PNG with its id (HTML `id`, Markdown file name), alt text and caption.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// Unique id: letters, digits, `-` and `_`, starting with a letter.
    pub id: String,
    /// The PNG bytes.
    pub png: Vec<u8>,
    /// Alt text: what the picture shows, for screen readers and broken images.
    pub alt: String,
    /// Caption under the picture.
    pub caption: String,
}

/// A table of text cells. Cells are plain text (escaped on output).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    /// Unique id.
    pub id: String,
    /// Caption above the table.
    pub caption: String,
    /// Column headers.
    pub headers: Vec<String>,
    /// Rows, each with one cell per header.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with these headers and no rows yet.
    pub fn new(id: &str, caption: &str, headers: &[&str]) -> Self {
        Table {
            id: id.to_owned(),
            caption: caption.to_owned(),
            headers: headers.iter().map(|h| h.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Append a row.
    pub fn row<S: ToString>(&mut self, cells: &[S]) -> &mut Self {
        self.rows
            .push(cells.iter().map(|c| c.to_string()).collect());
        self
    }

    /// Whether column `j` holds the paper's values (its header mentions "paper").
    pub fn is_paper_column(&self, j: usize) -> bool {
        self.headers
            .get(j)
            .is_some_and(|h| h.to_lowercase().contains("paper"))
    }
}

/// One line of a paper-versus-ours table.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// What is measured, e.g. "GP recognition rate".
    pub what: String,
    /// The paper's value as printed, `None` where the paper has none.
    pub paper: Option<String>,
    /// Ours, e.g. "81.2% (78.9–83.4)".
    pub ours: String,
    /// A short remark (conditions, why they differ).
    pub note: String,
}

impl Comparison {
    /// A comparison line.
    pub fn new(what: &str, paper: Option<&str>, ours: &str, note: &str) -> Self {
        Comparison {
            what: what.to_owned(),
            paper: paper.map(str::to_owned),
            ours: ours.to_owned(),
            note: note.to_owned(),
        }
    }
}

/// One piece of a report, in order.
#[derive(Clone, Debug, PartialEq)]
pub enum Block {
    /// A section (level 2) or subsection (level 3) heading.
    Heading {
        /// 2 or 3.
        level: u8,
        /// Heading text.
        text: String,
        /// Anchor id.
        id: String,
    },
    /// A paragraph of plain text.
    Paragraph(String),
    /// Preformatted text (terminal output, a command).
    Code(String),
    /// A picture.
    Figure(Figure),
    /// A table.
    Table(Table),
}

/// The report being built.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Report {
    /// Title (HTML `<title>` and top heading).
    pub title: String,
    /// The seed everything random was drawn from.
    pub seed: Option<u64>,
    /// The command line that produced the report.
    pub command_line: Option<String>,
    /// Other facts shown at the top (version, date, machine, run time), in order.
    pub meta: Vec<(String, String)>,
    /// The body.
    pub blocks: Vec<Block>,
}

/// Where [`Report::write`] put things.
#[derive(Clone, Debug, PartialEq)]
pub struct Written {
    /// The self-contained HTML file.
    pub html: PathBuf,
    /// The Markdown file.
    pub markdown: PathBuf,
    /// The figure files written beside the Markdown.
    pub figures: Vec<PathBuf>,
}

/// A heading's text as an id: lower case, runs of other characters to `-`.
pub fn slug(text: &str) -> String {
    let mut s = String::new();
    for c in text.chars() {
        if c.is_ascii_alphanumeric() {
            s.push(c.to_ascii_lowercase());
        } else if !s.ends_with('-') && !s.is_empty() {
            s.push('-');
        }
    }
    while s.ends_with('-') {
        s.pop();
    }
    if !s.starts_with(|c: char| c.is_ascii_alphabetic()) {
        s.insert_str(0, "s-");
    }
    s
}

fn check_id(id: &str) -> Result<()> {
    let ok = id.starts_with(|c: char| c.is_ascii_alphabetic())
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if ok {
        Ok(())
    } else {
        Err(Error::Invalid(format!(
            "report id {id:?}: use letters, digits, '-' and '_', starting with a letter"
        )))
    }
}

impl Report {
    /// An empty report.
    pub fn new(title: &str) -> Self {
        Report {
            title: title.to_owned(),
            ..Report::default()
        }
    }

    /// Record the seed.
    pub fn seed(&mut self, seed: u64) -> &mut Self {
        self.seed = Some(seed);
        self
    }

    /// Record the command line.
    pub fn command_line(&mut self, command: &str) -> &mut Self {
        self.command_line = Some(command.to_owned());
        self
    }

    /// Add a fact for the top of the report.
    pub fn meta(&mut self, key: &str, value: &str) -> &mut Self {
        self.meta.push((key.to_owned(), value.to_owned()));
        self
    }

    /// Start a section.
    pub fn section(&mut self, title: &str) -> &mut Self {
        self.heading(2, title)
    }

    /// Start a subsection.
    pub fn subsection(&mut self, title: &str) -> &mut Self {
        self.heading(3, title)
    }

    fn heading(&mut self, level: u8, text: &str) -> &mut Self {
        self.blocks.push(Block::Heading {
            level,
            text: text.to_owned(),
            id: slug(text),
        });
        self
    }

    /// Add a paragraph.
    pub fn paragraph(&mut self, text: &str) -> &mut Self {
        self.blocks.push(Block::Paragraph(text.to_owned()));
        self
    }

    /// Add preformatted text.
    pub fn code(&mut self, text: &str) -> &mut Self {
        self.blocks.push(Block::Code(text.to_owned()));
        self
    }

    /// Add a picture (encoded as PNG now).
    pub fn figure(
        &mut self,
        id: &str,
        image: &Image,
        alt: &str,
        caption: &str,
    ) -> Result<&mut Self> {
        self.figure_png(id, image.to_png()?, alt, caption)
    }

    /// Add a picture already encoded as PNG; it must decode.
    pub fn figure_png(
        &mut self,
        id: &str,
        png: Vec<u8>,
        alt: &str,
        caption: &str,
    ) -> Result<&mut Self> {
        check_id(id)?;
        if alt.trim().is_empty() {
            return Err(Error::Invalid(format!("figure {id}: alt text is empty")));
        }
        Image::from_png(&png)?;
        self.blocks.push(Block::Figure(Figure {
            id: id.to_owned(),
            png,
            alt: alt.to_owned(),
            caption: caption.to_owned(),
        }));
        Ok(self)
    }

    /// Add a table; every row must have one cell per header.
    pub fn table(&mut self, table: Table) -> Result<&mut Self> {
        check_id(&table.id)?;
        if table.headers.is_empty() {
            return Err(Error::Invalid(format!("table {}: no columns", table.id)));
        }
        for (i, r) in table.rows.iter().enumerate() {
            if r.len() != table.headers.len() {
                return Err(Error::Invalid(format!(
                    "table {}: row {i} has {} cells for {} columns",
                    table.id,
                    r.len(),
                    table.headers.len()
                )));
            }
        }
        self.blocks.push(Block::Table(table));
        Ok(self)
    }

    /// Add a paper-versus-ours table: quantity | paper | gpsort | note ("—" where the paper
    /// reports nothing).
    pub fn comparison(
        &mut self,
        id: &str,
        caption: &str,
        rows: &[Comparison],
    ) -> Result<&mut Self> {
        let mut t = Table::new(id, caption, &["quantity", "paper", "gpsort", "note"]);
        for r in rows {
            t.row(&[
                r.what.as_str(),
                r.paper.as_deref().unwrap_or("—"),
                r.ours.as_str(),
                r.note.as_str(),
            ]);
        }
        self.table(t)
    }

    /// Every id in the document (headings, figures, tables) must be unique.
    fn check_unique_ids(&self) -> Result<()> {
        let mut seen = HashSet::new();
        for b in &self.blocks {
            let id = match b {
                Block::Heading { id, .. } => id,
                Block::Figure(f) => &f.id,
                Block::Table(t) => &t.id,
                _ => continue,
            };
            if !seen.insert(id.as_str()) {
                return Err(Error::DuplicateId(id.clone()));
            }
        }
        Ok(())
    }

    /// Figures in order.
    pub fn figures(&self) -> impl Iterator<Item = &Figure> {
        self.blocks.iter().filter_map(|b| match b {
            Block::Figure(f) => Some(f),
            _ => None,
        })
    }

    /// Tables in order.
    pub fn tables(&self) -> impl Iterator<Item = &Table> {
        self.blocks.iter().filter_map(|b| match b {
            Block::Table(t) => Some(t),
            _ => None,
        })
    }

    /// The self-contained HTML page.
    pub fn to_html(&self) -> Result<String> {
        self.check_unique_ids()?;
        Ok(html::render(self))
    }

    /// The Markdown text; figures are linked as `<figure_dir>/<id>.png` (`figure_dir` may be
    /// empty for "beside the file").
    pub fn to_markdown(&self, figure_dir: &str) -> Result<String> {
        self.check_unique_ids()?;
        Ok(markdown::render(self, figure_dir))
    }

    /// Write the HTML page to `path`, atomically.
    pub fn write_html(&self, path: &Path) -> Result<()> {
        write_atomic(path, self.to_html()?.as_bytes())
    }

    /// Write the Markdown to `path` and each figure as `<id>.png` beside it; returns the
    /// figure paths. Each file is written atomically; the Markdown last, so it never links a
    /// figure that is not there yet.
    pub fn write_markdown(&self, path: &Path) -> Result<Vec<PathBuf>> {
        let text = self.to_markdown("")?;
        let dir = path.parent().unwrap_or(Path::new(""));
        let mut written = Vec::new();
        for f in self.figures() {
            let p = dir.join(format!("{}.png", f.id));
            write_atomic(&p, &f.png)?;
            written.push(p);
        }
        write_atomic(path, text.as_bytes())?;
        Ok(written)
    }

    /// Write `dir/report.html` and `dir/report.md` (figures beside it).
    pub fn write(&self, dir: &Path) -> Result<Written> {
        let html = dir.join("report.html");
        let markdown = dir.join("report.md");
        self.write_html(&html)?;
        let figures = self.write_markdown(&markdown)?;
        Ok(Written {
            html,
            markdown,
            figures,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slugs_are_valid_ids() {
        assert_eq!(slug("Table I: sorting"), "table-i-sorting");
        assert_eq!(slug("3. Ablations"), "s-3-ablations");
        assert!(check_id(&slug("—")).is_ok());
        assert!(check_id("bad id").is_err());
    }

    #[test]
    fn duplicate_ids_and_ragged_rows_are_refused() {
        let mut r = Report::new("x");
        r.section("A").section("A");
        assert!(matches!(r.to_html(), Err(Error::DuplicateId(_))));
        let mut t = Table::new("t", "", &["a", "b"]);
        t.row(&["1"]);
        assert!(Report::new("x").table(t).is_err());
        assert!(
            Report::new("x")
                .figure_png("f", b"nope".to_vec(), "alt", "")
                .is_err()
        );
    }
}
