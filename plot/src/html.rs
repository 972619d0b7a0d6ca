//! `index.html`: one self-contained page (figures inlined, no scripts, no network) that a
//! CI artifact viewer or a mail client shows as it is.

use base64::Engine as _;

/// A table of the page.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct IndexTable {
    /// Heading above it.
    pub title: String,
    /// Column names.
    pub header: Vec<String>,
    /// Rows, as many cells as `header`.
    pub rows: Vec<Vec<String>>,
}

/// What the page shows, top to bottom: tables, then figures.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct IndexPage {
    /// Page title and first heading.
    pub title: String,
    /// Lines under the title (what ran, where).
    pub lines: Vec<String>,
    /// The tables.
    pub tables: Vec<IndexTable>,
    /// `(caption, file name, file bytes)`: SVGs are inlined as markup, PNGs as data URIs.
    pub figures: Vec<(String, String, Vec<u8>)>,
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The page's HTML.
pub fn index_html(page: &IndexPage) -> String {
    let mut h = String::new();
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">");
    h.push_str(&format!("<title>{}</title>", escape(&page.title)));
    h.push_str(
        "<style>body{font-family:sans-serif;margin:2em;max-width:1250px}\
         table{border-collapse:collapse;margin:0.5em 0 1.5em}\
         td,th{border:1px solid #bbb;padding:2px 8px;text-align:right}\
         th{background:#eee}td:first-child{text-align:left}\
         figure{margin:1em 0}figcaption{font-weight:bold;margin-bottom:0.3em}\
         img,svg{max-width:100%;height:auto}</style></head><body>\n",
    );
    h.push_str(&format!("<h1>{}</h1>\n", escape(&page.title)));
    for l in &page.lines {
        h.push_str(&format!("<p>{}</p>\n", escape(l)));
    }
    for t in &page.tables {
        h.push_str(&format!("<h2>{}</h2>\n<table><tr>", escape(&t.title)));
        for c in &t.header {
            h.push_str(&format!("<th>{}</th>", escape(c)));
        }
        h.push_str("</tr>\n");
        for r in &t.rows {
            h.push_str("<tr>");
            for c in r {
                h.push_str(&format!("<td>{}</td>", escape(c)));
            }
            h.push_str("</tr>\n");
        }
        h.push_str("</table>\n");
    }
    for (caption, name, bytes) in &page.figures {
        h.push_str(&format!(
            "<figure id=\"{}\"><figcaption>{}</figcaption>\n",
            escape(name),
            escape(caption)
        ));
        if name.ends_with(".svg") {
            let svg = String::from_utf8_lossy(bytes);
            // Drop the XML declaration: it is not allowed inside HTML.
            let body = match svg.find("<svg") {
                Some(i) => &svg[i..],
                None => &svg[..],
            };
            h.push_str(body);
        } else {
            h.push_str(&format!(
                "<img alt=\"{}\" src=\"data:image/png;base64,{}\">",
                escape(name),
                base64::engine::general_purpose::STANDARD.encode(bytes)
            ));
        }
        h.push_str("</figure>\n");
    }
    h.push_str("</body></html>\n");
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped_and_figures_inlined() {
        let page = IndexPage {
            title: "a <b> & c".into(),
            lines: vec![],
            tables: vec![IndexTable {
                title: "t".into(),
                header: vec!["x".into()],
                rows: vec![vec!["<1>".into()]],
            }],
            figures: vec![
                ("f".into(), "f.png".into(), vec![1, 2, 3]),
                (
                    "g".into(),
                    "g.svg".into(),
                    b"<?xml version=\"1.0\"?>\n<svg></svg>".to_vec(),
                ),
            ],
        };
        let h = index_html(&page);
        assert!(h.contains("a &lt;b&gt; &amp; c") && h.contains("&lt;1&gt;"));
        assert!(h.contains("data:image/png;base64,AQID"));
        assert!(h.contains("<svg></svg>") && !h.contains("<?xml"));
    }
}
