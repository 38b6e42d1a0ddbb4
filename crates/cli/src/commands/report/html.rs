//! The page: sections of figures and tables written as one self-contained HTML file (inline
//! CSS, no scripts, images referenced by relative file name).

use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::path::Path;

/// One image on the page.
pub struct Figure {
    /// File name beside `index.html`.
    pub file: String,
    /// Caption under it.
    pub caption: String,
    /// Display width in CSS pixels (None: the image's own).
    pub width_px: Option<u32>,
}

impl Figure {
    /// A figure shown at `width_px`.
    pub fn new(file: impl Into<String>, caption: impl Into<String>, width_px: u32) -> Figure {
        Figure {
            file: file.into(),
            caption: caption.into(),
            width_px: Some(width_px),
        }
    }
}

/// One table on the page.
pub struct Table {
    /// Caption above it.
    pub caption: String,
    /// Column headers.
    pub header: Vec<String>,
    /// Rows of cells (text).
    pub rows: Vec<Vec<String>>,
}

/// One section: our figure beside what the paper shows.
pub struct Section {
    /// Anchor id.
    pub id: String,
    /// Heading.
    pub title: String,
    /// What the paper shows or claims (one or two sentences).
    pub paper: String,
    /// What we get.
    pub ours: String,
    /// Where we differ and why.
    pub differ: String,
    /// Rows of figures.
    pub figure_rows: Vec<Vec<Figure>>,
    /// Tables.
    pub tables: Vec<Table>,
}

/// Escape text for HTML content and attribute values.
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            _ => o.push(c),
        }
    }
    o
}

const STYLE: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,Ubuntu,sans-serif;\
max-width:1180px;margin:0 auto;padding:16px 24px;color:#222;line-height:1.45}\
h1{font-size:1.6em;margin-bottom:4px}h2{border-bottom:1px solid #ddd;padding-bottom:4px;margin-top:36px}\
p.meta{color:#666;font-size:.9em}nav ol{columns:2;font-size:.95em}\
.claim{display:grid;grid-template-columns:9em 1fr;gap:4px 12px;margin:8px 0 14px}\
.claim b{color:#555}.row{display:flex;flex-wrap:wrap;gap:14px;align-items:flex-start;margin:10px 0}\
figure{margin:0;text-align:center}figure img{border:1px solid #ccc;background:#fff;max-width:100%}\
figcaption{font-size:.85em;color:#444;max-width:560px;margin:2px auto 0}\
table{border-collapse:collapse;margin:8px 0 18px;font-size:.88em}\
caption{text-align:left;font-weight:600;padding:4px 0}\
th,td{border:1px solid #d6d6d6;padding:3px 8px;text-align:left}th{background:#f2f2f2}\
td.num,th.num{text-align:right;font-variant-numeric:tabular-nums}tbody tr:nth-child(even){background:#fafafa}";

/// Whether a cell is a number (with an optional unit), to right-align it.
fn is_number(c: &str) -> bool {
    let t = c.trim();
    let t = [" ms", " µs", " s", " %"]
        .iter()
        .find_map(|u| t.strip_suffix(u))
        .unwrap_or(t);
    t.parse::<f64>().is_ok() || t == "n/a"
}

/// Write the page to `path`.
pub fn write_page(path: &Path, title: &str, intro: &[String], sections: &[Section]) -> Result<()> {
    let mut h = String::new();
    let _ = writeln!(h, "<!DOCTYPE html>");
    let _ = writeln!(h, "<html lang=\"en\">");
    let _ = writeln!(
        h,
        "<head>\n<meta charset=\"utf-8\">\n<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>{}</title>\n<style>{STYLE}</style>\n</head>",
        esc(title)
    );
    let _ = writeln!(h, "<body>\n<h1>{}</h1>", esc(title));
    for p in intro {
        let _ = writeln!(h, "<p class=\"meta\">{}</p>", esc(p));
    }
    let _ = writeln!(h, "<nav>\n<ol>");
    for s in sections {
        let _ = writeln!(
            h,
            "<li><a href=\"#{}\">{}</a></li>",
            esc(&s.id),
            esc(&s.title)
        );
    }
    let _ = writeln!(h, "</ol>\n</nav>");
    for s in sections {
        let _ = writeln!(
            h,
            "<section id=\"{}\">\n<h2>{}</h2>",
            esc(&s.id),
            esc(&s.title)
        );
        let _ = writeln!(h, "<div class=\"claim\">");
        for (k, v) in [
            ("The paper", &s.paper),
            ("Ours", &s.ours),
            ("Where we differ", &s.differ),
        ] {
            if !v.is_empty() {
                let _ = writeln!(h, "<b>{k}</b><span>{}</span>", esc(v));
            }
        }
        let _ = writeln!(h, "</div>");
        for row in &s.figure_rows {
            let _ = writeln!(h, "<div class=\"row\">");
            for f in row {
                let w = f
                    .width_px
                    .map(|w| format!(" width=\"{w}\""))
                    .unwrap_or_default();
                let fw = f
                    .width_px
                    .map(|w| format!(" style=\"width:{}px\"", w.max(150)))
                    .unwrap_or_default();
                let _ = writeln!(
                    h,
                    "<figure{fw}><img src=\"{}\" alt=\"{}\"{w}><figcaption>{}</figcaption></figure>",
                    esc(&f.file),
                    esc(&f.caption),
                    esc(&f.caption)
                );
            }
            let _ = writeln!(h, "</div>");
        }
        for t in &s.tables {
            let _ = writeln!(
                h,
                "<table>\n<caption>{}</caption>\n<thead><tr>",
                esc(&t.caption)
            );
            for (i, c) in t.header.iter().enumerate() {
                // A column of numbers gets a right-aligned header too.
                let numeric = !t.rows.is_empty()
                    && t.rows.iter().all(|r| r.get(i).is_none_or(|c| is_number(c)));
                let class = if numeric { " class=\"num\"" } else { "" };
                let _ = write!(h, "<th{class}>{}</th>", esc(c));
            }
            let _ = writeln!(h, "</tr></thead>\n<tbody>");
            for r in &t.rows {
                let _ = write!(h, "<tr>");
                for c in r {
                    let class = if is_number(c) { " class=\"num\"" } else { "" };
                    let _ = write!(h, "<td{class}>{}</td>", esc(c));
                }
                let _ = writeln!(h, "</tr>");
            }
            let _ = writeln!(h, "</tbody>\n</table>");
        }
        let _ = writeln!(h, "</section>");
    }
    let _ = writeln!(h, "</body>\n</html>");
    brdf_core::io::write_atomic(path, h.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
}
