//! Cargo-style diagnostics: `error: message`, ` --> file:line:col`, the source line and carets.

use std::ops::Range;

use annotate_snippets::{Level, Renderer, Snippet};

/// One problem in a scenario file.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostic {
    /// What is wrong, naming the key, the value and what was expected.
    pub message: String,
    /// Byte span in the file, when known.
    pub span: Option<Range<usize>>,
}

/// A scenario that cannot be used: every problem found, rendered against the source.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{rendered}")]
pub struct ScenarioError {
    /// The file.
    pub path: String,
    /// All problems, in file order.
    pub diagnostics: Vec<Diagnostic>,
    /// Rendered text (cargo style).
    pub rendered: String,
}

impl ScenarioError {
    /// Builds the error, rendering each diagnostic against `src`.
    pub fn new(path: &str, src: &str, mut diagnostics: Vec<Diagnostic>) -> Self {
        diagnostics.sort_by_key(|d| d.span.as_ref().map(|s| s.start).unwrap_or(usize::MAX));
        let renderer = Renderer::plain();
        let mut out = Vec::new();
        for d in &diagnostics {
            match &d.span {
                Some(span) if span.end <= src.len() && !src.is_empty() => {
                    // Snap the span to character boundaries (a parser span may point inside a
                    // multi-byte character) and give an empty span one character.
                    let mut start = span.start.min(src.len());
                    while start > 0 && !src.is_char_boundary(start) {
                        start -= 1;
                    }
                    let mut end = span.end.max(start).min(src.len());
                    while end < src.len() && !src.is_char_boundary(end) {
                        end += 1;
                    }
                    if end == start && end < src.len() {
                        end += 1;
                        while end < src.len() && !src.is_char_boundary(end) {
                            end += 1;
                        }
                    }
                    let span = start..end;
                    let msg = Level::Error.title(&d.message).snippet(
                        Snippet::source(src)
                            .origin(path)
                            .fold(true)
                            .annotation(Level::Error.span(span)),
                    );
                    out.push(renderer.render(msg).to_string());
                }
                _ => out.push(format!("error: {}\n  --> {path}", d.message)),
            }
        }
        Self {
            path: path.to_string(),
            diagnostics,
            rendered: out.join("\n\n"),
        }
    }

    /// A single problem with no span (for example an unreadable file).
    pub fn plain(path: &str, message: String) -> Self {
        Self::new(
            path,
            "",
            vec![Diagnostic {
                message,
                span: None,
            }],
        )
    }
}
