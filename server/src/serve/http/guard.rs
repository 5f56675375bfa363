//! Request guards, outermost first: the `Host` check (DNS rebinding), the cross-site checks on
//! mutating requests (`Origin`, and a form-proof request shape where no token is set), the
//! bearer token, and counting error responses.
//!
//! A hostile page can make the artist's browser send requests to loopback. It cannot read the
//! answers (no CORS grant), but a "simple" cross-site POST is sent without asking first. So a
//! mutating request must come from an allowed origin, and without a token it must also be one
//! that no HTML form can send: a PUT (which a cross-site page can only send after a CORS
//! preflight, which fails), or a POST with `X-Kiln: 1` or a Content-Type a form cannot send.

use std::net::IpAddr;

use axum::extract::{Request, State};
use axum::http::{header, HeaderMap, Method};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::errors::ApiError;
use super::AppState;

fn mutating(method: &Method) -> bool {
    !matches!(*method, Method::GET | Method::HEAD | Method::OPTIONS)
}

/// Compares without an early exit, so the time taken says nothing about the token.
fn same(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// The host part of a `Host` header or an origin's authority: `[::1]:8080` → `::1`.
fn host_name(authority: &str) -> &str {
    if let Some(rest) = authority.strip_prefix('[') {
        return rest.split(']').next().unwrap_or(rest);
    }
    authority.rsplit_once(':').map_or(authority, |(h, port)| {
        if port.chars().all(|c| c.is_ascii_digit()) {
            h
        } else {
            authority
        }
    })
}

/// An IP address or `localhost` can't be rebound to another machine's name; any other name
/// must be one the user allowed.
pub fn host_allowed(host: &str, allowed: &[String]) -> bool {
    let name = host_name(host).trim_end_matches('.');
    name.parse::<IpAddr>().is_ok()
        || name.eq_ignore_ascii_case("localhost")
        || allowed.iter().any(|a| a.eq_ignore_ascii_case(name))
}

/// `Host` must name this server (a request with none, from a plain HTTP/1.0 tool, passes).
pub async fn host(State(state): State<AppState>, request: Request, next: Next) -> Response {
    let host = request
        .headers()
        .get(header::HOST)
        .map(|v| v.to_str().unwrap_or("\u{fffd}"));
    if let Some(host) = host {
        if !host_allowed(host, &state.config.allow_hosts) {
            state.live.stats.http_error();
            return ApiError::misdirected(host).into_response();
        }
    }
    next.run(request).await
}

/// Content types an HTML form (or a no-preflight `fetch`) can send.
fn form_content_type(headers: &HeaderMap) -> bool {
    let Some(ct) = headers.get(header::CONTENT_TYPE) else {
        return true;
    };
    let essence = ct
        .to_str()
        .unwrap_or("")
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_ascii_lowercase();
    matches!(
        essence.as_str(),
        "text/plain" | "application/x-www-form-urlencoded" | "multipart/form-data"
    )
}

/// Why a mutating request looks cross-site, if it does.
fn cross_site(state: &AppState, request: &Request) -> Option<String> {
    let headers = request.headers();
    if let Some(origin) = headers.get(header::ORIGIN) {
        let origin = origin.to_str().unwrap_or("\u{fffd}");
        let host = headers.get(header::HOST).and_then(|v| v.to_str().ok());
        let same_origin = host.is_some_and(|h| origin == format!("http://{h}"));
        let listed = state.config.cors.iter().any(|a| a == "*" || a == origin);
        if !same_origin && !listed {
            return Some(format!(
                "requests from the origin `{origin}` may not change this server (pass --cors to allow it)"
            ));
        }
    }
    let form_proof = request.method() != Method::POST
        || headers.contains_key("x-kiln")
        || !form_content_type(headers);
    if state.config.token.is_none() && !form_proof {
        return Some(
            "a POST without a token must send `X-Kiln: 1` or a Content-Type a form cannot send (use PUT, or add the header)".into(),
        );
    }
    None
}

/// Cross-site checks, then the token, on every mutating request; counts error responses.
pub async fn mutations(State(state): State<AppState>, request: Request, next: Next) -> Response {
    if mutating(request.method()) {
        if let Some(why) = cross_site(&state, &request) {
            state.live.stats.http_error();
            return ApiError::forbidden(why).into_response();
        }
        if let Some(token) = &state.config.token {
            if !bearer_matches(request.headers(), token) {
                state.live.stats.http_error();
                return ApiError::unauthorized().into_response();
            }
        }
    }
    let response = next.run(request).await;
    if response.status().is_client_error() || response.status().is_server_error() {
        state.live.stats.http_error();
    }
    response
}

/// Whether the request carries `Authorization: Bearer <token>`.
pub fn bearer_matches(headers: &HeaderMap, token: &str) -> bool {
    headers
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "))
        .map(str::trim)
        .is_some_and(|g| same(g.as_bytes(), token.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hosts_are_ip_addresses_localhost_or_allowed_names() {
        let allowed = vec!["grading.local".to_string()];
        for ok in [
            "127.0.0.1:8080",
            "127.0.0.1",
            "[::1]:8080",
            "localhost:8080",
            "LOCALHOST",
            "localhost.",
            "10.0.0.5:80",
            "grading.local:8080",
        ] {
            assert!(host_allowed(ok, &allowed), "{ok}");
        }
        for bad in [
            "evil.example",
            "evil.example:8080",
            "localhost.evil.example",
            "127.0.0.1.nip.io",
            "",
        ] {
            assert!(!host_allowed(bad, &allowed), "{bad}");
        }
    }
}
