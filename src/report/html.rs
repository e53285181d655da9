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
         <figcaption>{} <i>Files: <code>{name}.png</code>, <code>{name}.svg</code>.</i>\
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
    let h = format!("{}{body}{PAGE_END}", page_start(title));
    std::fs::write(&path, h).map_err(|e| ReportError::io(&path, e))?;
    Ok(path)
}

/// Insert `section` (HTML) at the end of the page at `path`, before its
/// closing tags (appended if they are missing). A study adds its section to
/// the report this way.
pub fn append_section(path: &Path, section: &str) -> Result<(), ReportError> {
    let mut page = std::fs::read_to_string(path).map_err(|e| ReportError::io(path, e))?;
    let at = page.rfind(PAGE_END.trim_end()).unwrap_or(page.len());
    page.insert_str(at, section);
    std::fs::write(path, page).map_err(|e| ReportError::io(path, e))
}
