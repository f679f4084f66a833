//! A tiny document model rendered to Markdown and to self-contained HTML (figures are SVG
//! files beside `index.html`, with the PNG linked for printing). One model, two renderers,
//! so the two outputs always state the same thing.

use std::fmt::Write as _;

/// A table: header and rows of already formatted cells.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// Column titles.
    pub header: Vec<String>,
    /// Rows (each as long as the header).
    pub rows: Vec<Vec<String>>,
}

/// A block of the document.
#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    /// Heading of level 1–3.
    Heading(u8, String),
    /// A paragraph.
    Para(String),
    /// A bulleted list.
    List(Vec<String>),
    /// A table.
    Table(Table),
    /// A figure: file stem under `figures/` and its caption.
    Figure {
        /// Stem (`figures/<stem>.svg|png`).
        stem: String,
        /// Caption.
        caption: String,
    },
}

/// A report document.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Doc {
    /// Title.
    pub title: String,
    /// Blocks in order.
    pub blocks: Vec<Block>,
}

impl Doc {
    /// Append a heading.
    pub fn h(&mut self, level: u8, text: impl Into<String>) {
        self.blocks.push(Block::Heading(level, text.into()));
    }
    /// Append a paragraph.
    pub fn p(&mut self, text: impl Into<String>) {
        self.blocks.push(Block::Para(text.into()));
    }
    /// Append a list.
    pub fn list(&mut self, items: Vec<String>) {
        self.blocks.push(Block::List(items));
    }
    /// Append a table.
    pub fn table(&mut self, header: &[&str], rows: Vec<Vec<String>>) {
        self.blocks.push(Block::Table(Table {
            header: header.iter().map(|s| s.to_string()).collect(),
            rows,
        }));
    }
    /// Append a figure.
    pub fn figure(&mut self, stem: &str, caption: impl Into<String>) {
        self.blocks.push(Block::Figure {
            stem: stem.into(),
            caption: caption.into(),
        });
    }

    /// Stems of all figures, in order.
    pub fn figure_stems(&self) -> Vec<&str> {
        self.blocks
            .iter()
            .filter_map(|b| match b {
                Block::Figure { stem, .. } => Some(stem.as_str()),
                _ => None,
            })
            .collect()
    }

    /// Markdown rendering (figures as `figures/<stem>.svg`).
    pub fn markdown(&self) -> String {
        let mut s = format!("# {}\n\n", self.title);
        let mut fig = 0;
        for b in &self.blocks {
            match b {
                Block::Heading(l, t) => {
                    let _ = writeln!(s, "{} {t}\n", "#".repeat(*l as usize + 1));
                }
                Block::Para(t) => {
                    let _ = writeln!(s, "{t}\n");
                }
                Block::List(items) => {
                    for i in items {
                        let _ = writeln!(s, "- {i}");
                    }
                    s.push('\n');
                }
                Block::Table(t) => {
                    let esc = |c: &str| c.replace('|', "\\|");
                    let _ = writeln!(
                        s,
                        "| {} |",
                        t.header
                            .iter()
                            .map(|c| esc(c))
                            .collect::<Vec<_>>()
                            .join(" | ")
                    );
                    let _ = writeln!(s, "|{}", "---|".repeat(t.header.len()));
                    for r in &t.rows {
                        let _ = writeln!(
                            s,
                            "| {} |",
                            r.iter().map(|c| esc(c)).collect::<Vec<_>>().join(" | ")
                        );
                    }
                    s.push('\n');
                }
                Block::Figure { stem, caption } => {
                    fig += 1;
                    let _ = writeln!(
                        s,
                        "![Figure {fig}](figures/{stem}.svg)\n\n*Figure {fig}: {caption}* ([PNG](figures/{stem}.png))\n"
                    );
                }
            }
        }
        s
    }

    /// HTML rendering: one file, figures as `<img src="figures/<stem>.svg">`. A small inline
    /// script records, once the page has loaded, how many figures decoded
    /// (`img.complete && img.naturalWidth > 0`) in `#figure-status` and marks each image
    /// with `data-loaded`, so a headless browser can verify every figure.
    pub fn html(&self) -> String {
        let mut s = String::new();
        let _ = write!(
            s,
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>\n{}</style>\n</head>\n<body>\n<h1>{}</h1>\n",
            esc(&self.title),
            CSS,
            esc(&self.title)
        );
        let mut fig = 0;
        for b in &self.blocks {
            match b {
                Block::Heading(l, t) => {
                    let l = l + 1;
                    let id = slug(t);
                    let _ = writeln!(s, "<h{l} id=\"{id}\">{}</h{l}>", esc(t));
                }
                Block::Para(t) => {
                    let _ = writeln!(s, "<p>{}</p>", esc(t));
                }
                Block::List(items) => {
                    s.push_str("<ul>\n");
                    for i in items {
                        let _ = writeln!(s, "<li>{}</li>", esc(i));
                    }
                    s.push_str("</ul>\n");
                }
                Block::Table(t) => {
                    s.push_str("<table>\n<thead><tr>");
                    for c in &t.header {
                        let _ = write!(s, "<th>{}</th>", esc(c));
                    }
                    s.push_str("</tr></thead>\n<tbody>\n");
                    for r in &t.rows {
                        s.push_str("<tr>");
                        for c in r {
                            let _ = write!(s, "<td>{}</td>", esc(c));
                        }
                        s.push_str("</tr>\n");
                    }
                    s.push_str("</tbody>\n</table>\n");
                }
                Block::Figure { stem, caption } => {
                    fig += 1;
                    let _ = writeln!(
                        s,
                        "<figure id=\"fig-{stem}\">\n<img class=\"figure\" src=\"figures/{stem}.svg\" alt=\"Figure {fig}: {}\">\n<figcaption>Figure {fig}: {} (<a href=\"figures/{stem}.png\">PNG</a>)</figcaption>\n</figure>",
                        esc(caption),
                        esc(caption)
                    );
                }
            }
        }
        s.push_str("<p id=\"figure-status\" data-status=\"pending\">figures: pending</p>\n");
        s.push_str(SCRIPT);
        s.push_str("</body>\n</html>\n");
        s
    }
}

const CSS: &str = "body { font-family: 'DejaVu Sans', Arial, sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em; color: #111; line-height: 1.45; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.92em; }
th, td { border: 1px solid #999; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #eee; }
figure { margin: 1.2em 0; page-break-inside: avoid; }
img.figure { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-size: 0.92em; color: #333; }
@media print { body { max-width: none; } a { color: #000; } }
";

const SCRIPT: &str = "<script>
window.addEventListener('load', function () {
  var imgs = document.querySelectorAll('img.figure');
  var ok = 0;
  imgs.forEach(function (img) {
    var loaded = img.complete && img.naturalWidth > 0;
    img.setAttribute('data-loaded', loaded ? 'yes' : 'no');
    if (loaded) { ok += 1; }
  });
  var st = document.getElementById('figure-status');
  st.setAttribute('data-status', ok === imgs.length ? 'all-loaded' : 'missing');
  st.textContent = 'figures loaded: ' + ok + ' / ' + imgs.length;
});
</script>
";

/// HTML-escape text.
pub fn esc(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn slug(t: &str) -> String {
    let s: String = t
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect();
    s.trim_matches('-').to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn renders_both_formats() {
        let mut d = Doc {
            title: "t <x>".into(),
            ..Default::default()
        };
        d.h(1, "Drive");
        d.p("a & b");
        d.table(&["q", "v"], vec![vec!["ζ".into(), "0.05".into()]]);
        d.figure("map", "Stability map");
        let md = d.markdown();
        assert!(
            md.contains("## Drive")
                && md.contains("figures/map.svg")
                && md.contains("| ζ | 0.05 |")
        );
        let html = d.html();
        assert!(html.contains("a &amp; b") && html.contains("src=\"figures/map.svg\""));
        assert!(html.contains("figure-status"));
        assert_eq!(d.figure_stems(), vec!["map"]);
    }
}
