//! Reports: a titled list of sections, each made of paragraphs, tables and
//! figures (PNG files beside the page), written as one self-contained HTML
//! page. [`plot`] draws the figures.
//!
//! A stage of the pipeline contributes [`Section`]s; the demo's come from
//! [`crate::demo::report`], and later stages (a learned predictor, an
//! optimiser) push theirs onto the same [`Report`].

pub mod plot;

use crate::{Error, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One block of a section.
#[derive(Clone, Debug, PartialEq)]
pub enum Block {
    /// A paragraph of plain text (escaped when written).
    Text(String),
    /// A table: a header row and rows of cells (plain text).
    Table {
        /// Column titles.
        header: Vec<String>,
        /// Rows, each as long as the header.
        rows: Vec<Vec<String>>,
    },
    /// An image file in the report's folder, with a caption.
    Figure {
        /// File name relative to the report (a PNG).
        file: String,
        /// Caption under the image.
        caption: String,
    },
}

/// A titled section.
#[derive(Clone, Debug, PartialEq)]
pub struct Section {
    /// Anchor id (letters, digits, `-`).
    pub id: String,
    /// Heading.
    pub title: String,
    /// Contents, in order.
    pub blocks: Vec<Block>,
}

impl Section {
    /// An empty section.
    pub fn new(id: &str, title: &str) -> Section {
        Section {
            id: id.to_string(),
            title: title.to_string(),
            blocks: Vec::new(),
        }
    }

    /// Append a paragraph.
    pub fn text(mut self, s: impl Into<String>) -> Section {
        self.blocks.push(Block::Text(s.into()));
        self
    }

    /// Append a table.
    pub fn table(mut self, header: &[&str], rows: Vec<Vec<String>>) -> Section {
        self.blocks.push(Block::Table {
            header: header.iter().map(|s| s.to_string()).collect(),
            rows,
        });
        self
    }

    /// Append a figure.
    pub fn figure(mut self, file: &str, caption: impl Into<String>) -> Section {
        self.blocks.push(Block::Figure {
            file: file.to_string(),
            caption: caption.into(),
        });
        self
    }
}

/// A report: a title, a line under it, and sections.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Report {
    /// Page title.
    pub title: String,
    /// A line under the title (what ran, when, with what).
    pub subtitle: String,
    /// Sections, in order; the page opens with a list of them.
    pub sections: Vec<Section>,
}

/// `s` with `& < > " '` escaped for HTML text and attributes.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

const STYLE: &str =
    "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}\
table{border-collapse:collapse;margin:1em 0;font-size:0.9em}\
th,td{border:1px solid #bbb;padding:0.25em 0.6em;text-align:right}\
th{background:#eee}td:first-child,th:first-child{text-align:left}\
figure{margin:1em 0}img{max-width:100%;border:1px solid #ddd}\
figcaption{font-size:0.9em;color:#555}";

impl Report {
    /// The page as HTML. Every text is escaped; a table row longer or shorter
    /// than its header, or a section id with characters other than letters,
    /// digits and `-`, is an error.
    pub fn to_html(&self) -> Result<String> {
        let mut h = String::new();
        let t = escape(&self.title);
        let _ = write!(
            h,
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{t}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>{t}</h1>\n<p>{}</p>\n<ul>\n",
            escape(&self.subtitle)
        );
        for s in &self.sections {
            if s.id.is_empty() || !s.id.chars().all(|c| c.is_ascii_alphanumeric() || c == '-') {
                return Err(Error::InvalidArgument(format!(
                    "report section id {:?} must be letters, digits and '-'",
                    s.id
                )));
            }
            let _ = writeln!(h, "<li><a href=\"#{}\">{}</a></li>", s.id, escape(&s.title));
        }
        h.push_str("</ul>\n");
        for s in &self.sections {
            let _ = writeln!(h, "<h2 id=\"{}\">{}</h2>", s.id, escape(&s.title));
            for b in &s.blocks {
                match b {
                    Block::Text(p) => {
                        let _ = writeln!(h, "<p>{}</p>", escape(p));
                    }
                    Block::Table { header, rows } => {
                        h.push_str("<table>\n<tr>");
                        for c in header {
                            let _ = write!(h, "<th>{}</th>", escape(c));
                        }
                        h.push_str("</tr>\n");
                        for (i, r) in rows.iter().enumerate() {
                            if r.len() != header.len() {
                                return Err(Error::InvalidArgument(format!(
                                    "table row {i} of section {:?} has {} cells for {} columns",
                                    s.id,
                                    r.len(),
                                    header.len()
                                )));
                            }
                            h.push_str("<tr>");
                            for c in r {
                                let _ = write!(h, "<td>{}</td>", escape(c));
                            }
                            h.push_str("</tr>\n");
                        }
                        h.push_str("</table>\n");
                    }
                    Block::Figure { file, caption } => {
                        let _ = writeln!(
                            h,
                            "<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>",
                            escape(file),
                            escape(caption),
                            escape(caption)
                        );
                    }
                }
            }
        }
        h.push_str("</body>\n</html>\n");
        Ok(h)
    }

    /// Every figure's file name, in order.
    pub fn figures(&self) -> Vec<&str> {
        self.sections
            .iter()
            .flat_map(|s| s.blocks.iter())
            .filter_map(|b| match b {
                Block::Figure { file, .. } => Some(file.as_str()),
                _ => None,
            })
            .collect()
    }

    /// Write the page to `dir/name`; every figure must already be in `dir`
    /// (a missing one is an error naming it). Returns the page's path.
    pub fn write(&self, dir: &Path, name: &str) -> Result<PathBuf> {
        for f in self.figures() {
            let p = dir.join(f);
            if !p.is_file() {
                return Err(Error::InvalidArgument(format!(
                    "the report's figure {} was not written",
                    p.display()
                )));
            }
        }
        let html = self.to_html()?;
        let path = dir.join(name);
        write_atomic(&path, html.as_bytes())?;
        Ok(path)
    }
}

/// Write `bytes` to `path` through a temporary file beside it, renamed into
/// place: a reader sees the old file or the whole new one, never a part.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let name = path
        .file_name()
        .ok_or_else(|| Error::InvalidArgument(format!("{} names no file", path.display())))?;
    let tmp = path.with_file_name(format!(".{}.tmp", name.to_string_lossy()));
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| Error::Io { path: p, source }
    };
    std::fs::write(&tmp, bytes).map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io(path)(e)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped_and_rows_must_fit() {
        let mut r = Report {
            title: "a <b> & \"c\"".into(),
            subtitle: "x'y".into(),
            sections: vec![Section::new("one", "One")
                .text("1 < 2")
                .table(&["k", "v"], vec![vec!["<a>".into(), "&".into()]])],
        };
        let h = r.to_html().unwrap();
        assert!(h.contains("<title>a &lt;b&gt; &amp; &quot;c&quot;</title>"));
        assert!(h.contains("<p>x&#39;y</p>"));
        assert!(h.contains("<p>1 &lt; 2</p>"));
        assert!(h.contains("<td>&lt;a&gt;</td><td>&amp;</td>"));
        assert!(!h.contains("<a>"));
        r.sections[0].blocks.push(Block::Table {
            header: vec!["k".into()],
            rows: vec![vec!["1".into(), "2".into()]],
        });
        assert!(r
            .to_html()
            .unwrap_err()
            .to_string()
            .contains("2 cells for 1 columns"));
        r.sections[0] = Section::new("bad id\"", "t");
        assert!(r.to_html().is_err());
    }

    #[test]
    fn a_missing_figure_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let r = Report {
            title: "t".into(),
            subtitle: String::new(),
            sections: vec![Section::new("f", "F").figure("nope.png", "c")],
        };
        let e = r.write(dir.path(), "index.html").unwrap_err().to_string();
        assert!(e.contains("nope.png"), "{e}");
        assert!(!dir.path().join("index.html").exists());
    }
}
