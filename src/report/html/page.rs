//! The page around the report: the HTML skeleton, its inline style sheet (system fonts only,
//! nothing fetched), and escaping of every text that comes from the report.

use super::palette;

/// `text` safe inside HTML or SVG text and attribute values.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// The style sheet. Fonts are the reader's own (a generic family), so the page needs nothing
/// from outside.
fn style() -> String {
    format!(
        r#"
*{{box-sizing:border-box}}
body{{margin:0;background:#fff;color:#1b1b1b;font:14px/1.45 system-ui,-apple-system,"Segoe UI",sans-serif}}
.bar{{height:8px;background:{bar}}}
main{{max-width:1220px;margin:0 auto;padding:8px 20px 24px}}
h1{{font-size:22px;margin:14px 0 2px}}
h2{{font-size:18px;margin:26px 0 8px;border-bottom:1px solid #ddd;padding-bottom:3px}}
h3{{font-size:15px;margin:18px 0 6px}}
.sub{{color:#555;margin:0 0 10px}}
.note{{color:#555;font-size:13px}}
.warnings{{background:#fff4e5;border:2px solid #d55e00;border-radius:4px;padding:8px 14px;margin:12px 0}}
.warnings h2{{border:0;margin:2px 0 4px;color:#a33c00}}
.warnings ul{{margin:4px 0;padding-left:20px}}
.ok{{background:#eef7f1;border:1px solid #9ccbb0;border-radius:4px;padding:6px 14px;margin:12px 0}}
.tiles{{display:flex;flex-wrap:wrap;gap:10px;margin:10px 0}}
.tile{{border:1px solid #ccd;border-radius:4px;padding:6px 12px;min-width:150px}}
.tile .v{{font-size:20px;font-weight:600}}
.tile .l{{font-size:12px;color:#555}}
table{{border-collapse:collapse;margin:6px 0 12px;font-size:13px}}
th,td{{border:1px solid #ddd;padding:3px 8px;text-align:left;vertical-align:top}}
th{{background:#f4f5f8}}
td.n{{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}}
.ci{{color:#666;font-size:11px}}
code,.hash{{font-family:ui-monospace,"DejaVu Sans Mono",monospace;font-size:12px;word-break:break-all}}
figure{{margin:0}}
figcaption{{font-size:12.5px;color:#333;margin:2px 0 2px}}
.grid{{display:grid;gap:10px 14px;margin:8px 0}}
.pair{{display:flex;flex-wrap:wrap;gap:14px;align-items:flex-start}}
svg{{max-width:100%;height:auto;display:block}}
svg text{{font-family:system-ui,sans-serif;fill:#333}}
svg .tick{{font-size:11px}}
svg .axis-title{{font-size:12px}}
svg .legend{{font-size:11.5px}}
svg .empty{{font-size:13px;fill:#888}}
details{{margin:6px 0}}
summary{{cursor:pointer;color:#174a8b}}
"#,
        bar = palette::PAGE_BAR.hex()
    )
}

/// The whole document: `title` in the tab, `body` between the two page bars.
pub fn document(title: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{}</title>\n<style>{}</style>\n</head>\n<body>\n<div class=\"bar\"></div>\n\
         <main>\n{body}</main>\n<div class=\"bar\"></div>\n</body>\n</html>\n",
        escape(title),
        style()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markup_in_report_text_is_escaped() {
        assert_eq!(
            escape(r#"<b>"zone" & 'x'</b>"#),
            "&lt;b&gt;&quot;zone&quot; &amp; &#39;x&#39;&lt;/b&gt;"
        );
    }
}
