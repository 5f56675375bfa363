//! Static files from the web-ui folder only, through tower-http's `ServeDir`: the page's own
//! files at its top level (a plain name: no folders, so not `node_modules/` or `tests/`; no
//! `.`-files), and the page as built into the binary where the folder lacks a file (a binary
//! run far from its sources).

use std::path::PathBuf;

use axum::extract::Request;
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use tower::ServiceExt;
use tower_http::services::ServeDir;

use super::errors::ApiError;

const BUILT_IN: [(&str, &str, &str); 4] = [
    (
        "index.html",
        "text/html; charset=utf-8",
        include_str!("../../../../web-ui/index.html"),
    ),
    (
        "app.js",
        "text/javascript; charset=utf-8",
        include_str!("../../../../web-ui/app.js"),
    ),
    (
        "recipe.js",
        "text/javascript; charset=utf-8",
        include_str!("../../../../web-ui/recipe.js"),
    ),
    (
        "style.css",
        "text/css; charset=utf-8",
        include_str!("../../../../web-ui/style.css"),
    ),
];

/// The file name a URL path asks for, if it is a plain top-level name (`/` is `index.html`).
pub fn plain_name(url_path: &str) -> Option<&str> {
    let name = match url_path.strip_prefix('/')? {
        "" => "index.html",
        name => name,
    };
    let plain = !name.starts_with('.') && !name.contains(['/', '\\', '%', ':', '\0']);
    plain.then_some(name)
}

/// Serves `request` from `root`, or from the built-in page.
pub async fn serve(root: PathBuf, request: Request) -> Response {
    let path = request.uri().path().to_owned();
    if path.starts_with("/api/") {
        return ApiError::not_found("no such route; see /api/openapi.json").into_response();
    }
    let Some(name) = plain_name(&path).map(str::to_owned) else {
        return not_found(&path);
    };
    let files = ServeDir::new(root).append_index_html_on_directories(true);
    let Ok(response) = files.oneshot(request).await;
    if response.status() != StatusCode::NOT_FOUND {
        return with_charset(response.map(axum::body::Body::new));
    }
    match BUILT_IN.iter().find(|(n, _, _)| *n == name) {
        Some((_, content_type, text)) => {
            ([(header::CONTENT_TYPE, *content_type)], *text).into_response()
        }
        None => not_found(&path),
    }
}

/// The page's text files are UTF-8; say so, as `ServeDir` does not.
fn with_charset(mut response: Response) -> Response {
    let h = response.headers_mut();
    let text = h
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .filter(|t| t.starts_with("text/") && !t.contains("charset"))
        .map(|t| format!("{t}; charset=utf-8"));
    if let Some(v) = text.and_then(|t| HeaderValue::from_str(&t).ok()) {
        h.insert(header::CONTENT_TYPE, v);
    }
    response
}

fn not_found(path: &str) -> Response {
    ApiError::not_found(format!("{path}: not found")).into_response()
}
