//! `report.html`: `report.md` rendered by pulldown-cmark (CommonMark with tables) into
//! a self-contained page, each local figure embedded as a base64 data URI.

use std::path::Path;

use base64::Engine as _;
use pulldown_cmark::{CowStr, Event, Options, Parser, Tag, html};

const STYLE: &str = "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;line-height:1.45}\
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:4px 8px;text-align:left}\
th{background:#eee}img{max-width:100%}blockquote{border-left:4px solid #ccc;margin:0;padding-left:1em;color:#444}\
code{background:#f3f3f3}";

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// `md` as a self-contained HTML page titled `title`: a PNG an image refers to,
/// relative to `base`, is embedded; one that cannot be read keeps its link.
pub(super) fn to_html(md: &str, base: &Path, title: &str) -> String {
    let events = Parser::new_ext(md, Options::ENABLE_TABLES).map(|e| match e {
        Event::Start(Tag::Image { link_type, dest_url, title, id }) => {
            let embedded = std::fs::read(base.join(dest_url.as_ref()))
                .map(|bytes| format!("data:image/png;base64,{}", base64::engine::general_purpose::STANDARD.encode(bytes)));
            let dest_url = embedded.map_or(dest_url, CowStr::from);
            Event::Start(Tag::Image { link_type, dest_url, title, id })
        }
        e => e,
    });
    let mut body = String::with_capacity(md.len() * 2);
    html::push_html(&mut body, events);
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title>\n<style>{STYLE}</style></head><body>\n{body}</body></html>\n",
        escape(title)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn html_renders_tables_and_lists() {
        let h = to_html("# T\n\n| a | b |\n|---|---|\n| 1 | **2** |\n\n- x `y`\n", Path::new("."), "t <1>");
        assert!(h.contains("<th>a</th>") && h.contains("<td><strong>2</strong></td>") && h.contains("<li>x <code>y</code></li>"));
        assert!(h.contains("<title>t &lt;1&gt;</title>"), "{h}");
    }

    #[test]
    fn local_figures_are_embedded_and_missing_ones_keep_their_link() {
        let dir = std::env::temp_dir().join(format!("pia-html-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("figures")).expect("dir");
        let png = b"\x89PNG\r\n\x1a\nnot really";
        std::fs::write(dir.join("figures/a.png"), png).expect("write");
        let h = to_html("![A](figures/a.png)\n\n![B](figures/missing.png)\n", &dir, "t");
        let start = h.find("data:image/png;base64,").expect("embedded") + "data:image/png;base64,".len();
        let end = start + h[start..].find('"').expect("end of the URI");
        let decoded = base64::engine::general_purpose::STANDARD.decode(&h[start..end]).expect("base64");
        assert_eq!(decoded, png);
        assert!(h.contains("src=\"figures/missing.png\""), "{h}");
        std::fs::remove_dir_all(&dir).expect("clean");
    }
}
