//! Static files from the web-ui folder only: the page's own files at its top level (a plain
//! name: no folders, so not `node_modules/` or `tests/`; no `..`, no `.`-files, no escapes), and
//! the resolved file must still sit inside the folder. The page is also compiled in, for a
//! binary run far from its sources.

use std::path::{Path, PathBuf};

use axum::extract::State;
use axum::http::{header, Uri};
use axum::response::{IntoResponse, Response};

use super::errors::ApiError;
use super::state::AppState;

/// The page as built, served when the folder does not have the file (a binary run far from
/// its sources).
const BUILT_IN: [(&str, &str); 4] = [
    ("index.html", include_str!("../../../web-ui/index.html")),
    ("app.js", include_str!("../../../web-ui/app.js")),
    ("recipe.js", include_str!("../../../web-ui/recipe.js")),
    ("style.css", include_str!("../../../web-ui/style.css")),
];

fn content_type(path: &Path) -> &'static str {
    match path.extension().and_then(|e| e.to_str()).unwrap_or("") {
        "html" => "text/html; charset=utf-8",
        "js" | "mjs" => "text/javascript; charset=utf-8",
        "css" => "text/css; charset=utf-8",
        "json" => "application/json",
        "svg" => "image/svg+xml",
        "png" => "image/png",
        "jpg" | "jpeg" => "image/jpeg",
        "ico" => "image/x-icon",
        "wasm" => "application/wasm",
        _ => "application/octet-stream",
    }
}

/// `root`-relative file for a URL path, or `None` if the path is not a plain relative name.
pub fn resolve(root: &Path, url_path: &str) -> Option<PathBuf> {
    let rel = url_path.trim_start_matches('/');
    let rel = if rel.is_empty() || rel.ends_with('/') {
        format!("{rel}index.html")
    } else {
        rel.to_string()
    };
    let plain =
        !rel.is_empty() && !rel.starts_with('.') && !rel.contains(['/', '\\', '%', ':', '\0']);
    if !plain {
        return None;
    }
    let root = root.canonicalize().ok()?;
    let file = root.join(&rel).canonicalize().ok()?;
    (file.starts_with(&root) && file.is_file()).then_some(file)
}

pub async fn serve(State(state): State<AppState>, uri: Uri) -> Result<Response, ApiError> {
    let path = uri.path();
    if path.starts_with("/api/") {
        return Err(ApiError::not_found("no such route; see /api/openapi.json"));
    }
    match resolve(&state.config.web_ui, path) {
        Some(file) => {
            let bytes = tokio::fs::read(&file)
                .await
                .map_err(|_| ApiError::not_found(format!("{path}: not found")))?;
            Ok(([(header::CONTENT_TYPE, content_type(&file))], bytes).into_response())
        }
        None => {
            let name = match path.trim_start_matches('/') {
                "" => "index.html",
                name => name,
            };
            let (name, text) = BUILT_IN
                .iter()
                .find(|(n, _)| *n == name)
                .ok_or_else(|| ApiError::not_found(format!("{path}: not found")))?;
            Ok((
                [(header::CONTENT_TYPE, content_type(Path::new(name)))],
                *text,
            )
                .into_response())
        }
    }
}
