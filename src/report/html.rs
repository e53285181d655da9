//! The HTML page every report writes into: its head and end, a figure
//! embedded as base64 PNG, a page of its own and a study's section added to
//! an existing page.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use base64::Engine as _;

use super::plot::FigureFile;
use super::text::esc;
use super::ReportError;

/// The end of every page; [`append_section`] inserts before it.
pub(crate) const PAGE_END: &str = "</body></html>\n";

/// The page's head (title, style sheet) and its `<h1>`.
pub(crate) fn page_start(title: &str) -> String {
    let mut h = String::new();
    let title = esc(title);
    let _ = writeln!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <title>{title}</title><style>\
         body{{font-family:'DejaVu Sans',Verdana,sans-serif;max-width:1200px;margin:2em auto;\
         padding:0 1em;color:#222;line-height:1.45}}\
         table{{border-collapse:collapse;margin:0.8em 0;font-size:0.9em}}\
         th,td{{border:1px solid #ccc;padding:0.25em 0.55em;text-align:right}}\
         th{{background:#f0f0f0}} td.note{{text-align:left;max-width:32em}}\
         tr.null td{{color:#999}} td.l{{text-align:left}}\
         figure{{margin:1.5em 0;border-top:1px solid #ddd;padding-top:0.8em}}\
         figure img{{max-width:100%;height:auto}} figcaption{{font-size:0.92em;color:#444}}\
         .rule{{background:#f7f7f0;border-left:4px solid #cc9;padding:0.5em 1em}}\
         code{{background:#f4f4f4;padding:0 0.2em}}\
         nav.toc{{background:#fafafa;border:1px solid #ddd;padding:0.4em 1em;font-size:0.92em}}\
         </style></head><body>\n<h1>{title}</h1>"
    );
    h
}

/// One figure: its title, the PNG embedded as base64, the caption and the
/// names of its files.
pub(crate) fn figure_html(f: &FigureFile) -> Result<String, ReportError> {
    let bytes = std::fs::read(&f.png).map_err(|e| ReportError::io(&f.png, e))?;
    let b64 = base64::engine::general_purpose::STANDARD.encode(bytes);
    Ok(format!(
        "<figure id=\"{name}\"><h3>{}</h3><img alt=\"{}\" src=\"data:image/png;base64,{b64}\">\
         <figcaption>{} <i>Files: <a href=\"{name}.png\"><code>{name}.png</code></a>, \
         <a href=\"{name}.svg\"><code>{name}.svg</code></a> (vector).</i>\
         </figcaption></figure>\n",
        esc(&f.title),
        esc(&f.title),
        esc(&f.caption),
        name = esc(&f.name)
    ))
}

/// A page of its own: the head, `body` (HTML) and the end; written to
/// `out_dir/report.html`. For a study run on a database without samples to
/// fit: the page then holds the study sections alone.
pub fn write_page(out_dir: &Path, title: &str, body: &str) -> Result<PathBuf, ReportError> {
    let path = out_dir.join("report.html");
    let h = with_contents(&format!("{}{body}{PAGE_END}", page_start(title)));
    std::fs::write(&path, h).map_err(|e| ReportError::io(&path, e))?;
    Ok(path)
}

/// Where the table of contents starts and ends.
const TOC_START: &str = "\n<nav class=\"toc\">";
const TOC_END: &str = "</nav>\n";

/// `page` with a table of contents after its `<h1>`: a link to every `<h2>`
/// section (each given an id, `s1`, `s2`, ... unless it has one) and to
/// every figure (by its id). A contents list already there is replaced, so
/// a page that gains a section is given its contents anew.
pub(crate) fn with_contents(page: &str) -> String {
    let mut page = match (page.find(TOC_START), page.find(TOC_END)) {
        (Some(a), Some(b)) if b > a => format!("{}{}", &page[..a], &page[b + TOC_END.len()..]),
        _ => page.to_string(),
    };
    let mut links = Vec::new();
    let mut at = 0;
    let mut k = 0;
    while let Some(i) = page[at..].find("<h2").map(|i| at + i) {
        k += 1;
        let Some(close) = page[i..].find('>').map(|c| i + c) else {
            break;
        };
        let id = match page[i..close].find("id=\"") {
            Some(q) => page[i + q + 4..close]
                .split('"')
                .next()
                .unwrap_or("")
                .to_string(),
            None => {
                let id = format!("s{k}");
                page.insert_str(i + 3, &format!(" id=\"{id}\""));
                id
            }
        };
        let close = page[i..].find('>').map_or(i, |c| i + c);
        let end = page[close..].find("</h2>").map_or(close, |e| close + e);
        links.push(format!(
            "<li><a href=\"#{id}\">{}</a></li>",
            &page[close + 1..end]
        ));
        at = end;
    }
    let figures: Vec<String> = page
        .match_indices("<figure id=\"")
        .filter_map(|(i, m)| {
            let id = page[i + m.len()..].split('"').next()?;
            Some(format!("<a href=\"#{id}\">{id}</a>"))
        })
        .collect();
    if links.is_empty() && figures.is_empty() {
        return page;
    }
    let mut nav = format!("{TOC_START}<b>Contents</b><ul>{}</ul>", links.join(""));
    if !figures.is_empty() {
        let _ = write!(nav, "<p>Figures: {}</p>", figures.join(", "));
    }
    nav.push_str(TOC_END);
    let after_h1 = page.find("</h1>").map_or(0, |i| i + "</h1>".len());
    page.insert_str(after_h1, &nav);
    page
}

/// Insert `section` (HTML) at the end of the page at `path`, before its
/// closing tags (appended if they are missing). A study adds its section to
/// the report this way.
pub fn append_section(path: &Path, section: &str) -> Result<(), ReportError> {
    let mut page = std::fs::read_to_string(path).map_err(|e| ReportError::io(path, e))?;
    let at = page.rfind(PAGE_END.trim_end()).unwrap_or(page.len());
    page.insert_str(at, section);
    std::fs::write(path, with_contents(&page)).map_err(|e| ReportError::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contents_link_every_section_and_figure_and_are_rebuilt_once() {
        let page = format!(
            "{}<h2>Fits</h2><p>x</p><h2 id=\"accuracy\">Accuracy study</h2>\
             <figure id=\"alpha_c_vs_T\"></figure>{PAGE_END}",
            page_start("t")
        );
        let once = with_contents(&page);
        assert!(once.contains("<h2 id=\"s1\">Fits</h2>"), "{once}");
        assert!(once.contains("<li><a href=\"#s1\">Fits</a></li>"), "{once}");
        assert!(once.contains("<li><a href=\"#accuracy\">Accuracy study</a></li>"));
        assert!(once.contains("<a href=\"#alpha_c_vs_T\">alpha_c_vs_T</a>"));
        // applied again (a section appended), one list, the same links
        let twice = with_contents(&once);
        assert_eq!(twice.matches(TOC_START).count(), 1);
        assert_eq!(twice, once);
    }
}
