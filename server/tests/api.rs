//! Router tests with `tower::ServiceExt::oneshot`: every error status, the body limit, the auth
//! rules, static files and the documents. The LUT in use must survive every failed request.

mod common;

use std::sync::OnceLock;

use axum::body::Body;
use axum::http::{header, Request, StatusCode};
use axum::Router;
use common::{cube_bytes, scaled_lut};
use server::serve::{self, AppState, ServeArgs};
use tower::ServiceExt;

fn small(token: Option<&str>) -> ServeArgs {
    let mut args = ServeArgs::local((48, 27));
    args.fps = 5;
    args.token = token.map(str::to_string);
    args
}

/// Only failing requests reach this one, so its LUT must stay the startup LUT.
fn failing_state() -> &'static AppState {
    static STATE: OnceLock<AppState> = OnceLock::new();
    STATE.get_or_init(|| serve::build_state(&small(None)).expect("state"))
}

fn token_state() -> &'static AppState {
    static STATE: OnceLock<AppState> = OnceLock::new();
    STATE.get_or_init(|| serve::build_state(&small(Some("s3cret"))).expect("state"))
}

fn ok_state() -> &'static AppState {
    static STATE: OnceLock<AppState> = OnceLock::new();
    STATE.get_or_init(|| serve::build_state(&small(None)).expect("state"))
}

struct Answer {
    status: StatusCode,
    headers: axum::http::HeaderMap,
    body: Vec<u8>,
}

impl Answer {
    fn assert_ok(&self) {
        assert_eq!(
            self.status,
            StatusCode::OK,
            "{}",
            String::from_utf8_lossy(&self.body)
        );
    }

    fn json(&self) -> serde_json::Value {
        serde_json::from_slice(&self.body)
            .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&self.body)))
    }
}

async fn send(app: Router, request: Request<Body>) -> Answer {
    let response = app.oneshot(request).await.expect("infallible");
    let status = response.status();
    let headers = response.headers().clone();
    let body = axum::body::to_bytes(response.into_body(), usize::MAX)
        .await
        .expect("body")
        .to_vec();
    Answer {
        status,
        headers,
        body,
    }
}

fn req(method: &str, uri: &str, body: impl Into<Body>) -> Request<Body> {
    Request::builder()
        .method(method)
        .uri(uri)
        .body(body.into())
        .expect("request")
}

/// A failed request: the status, a JSON body with `error` and `detail`.
async fn expect_error(
    state: &AppState,
    request: Request<Body>,
    status: StatusCode,
) -> serde_json::Value {
    let uri = request.uri().to_string();
    let answer = send(serve::router(state.clone()), request).await;
    assert_eq!(
        answer.status,
        status,
        "{uri}: {}",
        String::from_utf8_lossy(&answer.body)
    );
    assert_eq!(
        answer
            .headers
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok()),
        Some("application/json"),
        "{uri}"
    );
    let json = answer.json();
    assert!(
        json["error"].is_string() && json["detail"].is_string(),
        "{uri}: {json}"
    );
    json
}

const TWO_CUBED: &str = "0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 1\n0 1 1\n1 1 1\n";

#[tokio::test]
async fn every_bad_request_gets_its_status_and_the_lut_stays() {
    let state = failing_state();
    let before = state.live.current().meta.id;

    // 400: malformed text, with the line.
    let body = format!("LUT_3D_SIZE 2\n{}", TWO_CUBED.replacen("1 1 0", "1 x 0", 1));
    let json = expect_error(state, req("PUT", "/api/lut", body), StatusCode::BAD_REQUEST).await;
    assert_eq!(json["error"], "malformed");
    assert_eq!(json["line"], 5, "{json}");
    // 400: empty body; POST is the same route (with the header that shows it is no form).
    let post = Request::builder()
        .method("POST")
        .uri("/api/lut")
        .header("x-kiln", "1")
        .body(Body::empty())
        .expect("request");
    expect_error(state, post, StatusCode::BAD_REQUEST).await;

    // 415: nothing a format recognises; a format name nobody knows.
    expect_error(
        state,
        req("PUT", "/api/lut", "hello there"),
        StatusCode::UNSUPPORTED_MEDIA_TYPE,
    )
    .await;
    expect_error(
        state,
        req("PUT", "/api/lut?format=lol", TWO_CUBED),
        StatusCode::UNSUPPORTED_MEDIA_TYPE,
    )
    .await;

    // 422: parses, but NaN entries, the wrong count.
    let nan = format!(
        "LUT_3D_SIZE 2\n{}",
        TWO_CUBED.replacen("0 1 1", "0 nan 1", 1)
    );
    let json = expect_error(
        state,
        req("PUT", "/api/lut", nan),
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert_eq!(json["line"], 8, "{json}");
    let extra = format!("LUT_3D_SIZE 2\n{TWO_CUBED}0 0 0\n");
    expect_error(
        state,
        req("PUT", "/api/lut", extra),
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    let short = format!("LUT_3D_SIZE 3\n{TWO_CUBED}{TWO_CUBED}{TWO_CUBED}");
    expect_error(
        state,
        req("PUT", "/api/lut", short),
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;

    // 413: over the limit, whether or not the length is declared.
    let big = vec![b'0'; serve::limits::Limits::default().max_body_bytes + 1];
    expect_error(
        state,
        req("PUT", "/api/lut", big.clone()),
        StatusCode::PAYLOAD_TOO_LARGE,
    )
    .await;
    let declared = Request::builder()
        .method("PUT")
        .uri("/api/lut")
        .header(
            header::CONTENT_LENGTH,
            (serve::limits::Limits::default().max_body_bytes + 1).to_string(),
        )
        .body(Body::from(big))
        .expect("request");
    expect_error(state, declared, StatusCode::PAYLOAD_TOO_LARGE).await;

    // Recipes: malformed JSON 400; JSON that is not a recipe, or a recipe that cannot be baked,
    // 422; a bad size 400.
    let json = expect_error(
        state,
        req("PUT", "/api/recipe", "{\n  \"ops\": [,]\n}"),
        StatusCode::BAD_REQUEST,
    )
    .await;
    assert!(json["line"].is_number(), "{json}");
    let wrong_type = r#"{"ops": [{"op": "exposure", "stops": "loud"}]}"#;
    let json = expect_error(
        state,
        req("PUT", "/api/recipe", wrong_type),
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert!(json["line"].is_number(), "{json}");
    expect_error(
        state,
        req("PUT", "/api/recipe", r#"{"ops": [{"op": "bloom"}]}"#),
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    let unbakeable = r#"{"ops": [{"op": "contrast", "amount": 1.1, "pivot": -1}]}"#;
    let json = expect_error(
        state,
        req("PUT", "/api/recipe", unbakeable),
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert!(
        json["detail"].as_str().unwrap_or("").contains("pivot"),
        "{json}"
    );
    expect_error(
        state,
        req("PUT", "/api/recipe?size=1000", "{}"),
        StatusCode::BAD_REQUEST,
    )
    .await;

    // Camera: malformed 400, invalid 422.
    expect_error(
        state,
        req("PUT", "/api/camera", "{"),
        StatusCode::BAD_REQUEST,
    )
    .await;
    expect_error(
        state,
        req("PUT", "/api/camera", r#"{"fov": 500}"#),
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    expect_error(
        state,
        req("PUT", "/api/camera", r#"{"zoom": 2}"#),
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;

    // Downloads and frames with bad queries.
    expect_error(
        state,
        req("GET", "/api/lut?format=lol", ""),
        StatusCode::BAD_REQUEST,
    )
    .await;
    expect_error(
        state,
        req("GET", "/api/lut?format=spi3d", ""),
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    expect_error(
        state,
        req("GET", "/api/frame?stage=nope", ""),
        StatusCode::BAD_REQUEST,
    )
    .await;
    expect_error(
        state,
        req("GET", "/api/frame?stage=hdr&format=png", ""),
        StatusCode::BAD_REQUEST,
    )
    .await;

    // Unknown routes, wrong methods, and no way out of web-ui/.
    expect_error(state, req("GET", "/api/nope", ""), StatusCode::NOT_FOUND).await;
    expect_error(
        state,
        req("DELETE", "/api/lut", ""),
        StatusCode::METHOD_NOT_ALLOWED,
    )
    .await;
    for path in [
        "/../Cargo.toml",
        "/%2e%2e/Cargo.toml",
        "/..%2fCargo.toml",
        "/.git/config",
        "//etc/passwd",
        "/index.html/../../Cargo.toml",
        // Only the page's own top-level files: not its packages or tests.
        "/node_modules/playwright-core/package.json",
        "/tests/ui.test.mjs",
        "/package.json/",
    ] {
        expect_error(state, req("GET", path, ""), StatusCode::NOT_FOUND).await;
    }

    assert_eq!(
        state.live.current().meta.id,
        before,
        "a failed request changed the LUT"
    );
    let stats = send(serve::router(state.clone()), req("GET", "/api/stats", ""))
        .await
        .json();
    assert_eq!(stats["lut"]["id"], before.as_str());
    assert_eq!(stats["lut"]["source"], "startup");
    assert_eq!(stats["reload_ms"]["http"]["count"], 0);
}

#[tokio::test]
async fn with_a_token_every_mutating_route_needs_it() {
    let state = token_state();
    let lut = cube_bytes(&scaled_lut(0.9, 5));
    for (method, uri, body) in [
        ("PUT", "/api/lut", lut.clone()),
        ("POST", "/api/lut", lut.clone()),
        ("PUT", "/api/recipe", b"{}".to_vec()),
        ("PUT", "/api/camera", b"{}".to_vec()),
        ("PUT", "/api/settings", b"{}".to_vec()),
    ] {
        let answer = send(serve::router(state.clone()), req(method, uri, body.clone())).await;
        assert_eq!(answer.status, StatusCode::UNAUTHORIZED, "{method} {uri}");
        assert_eq!(
            answer
                .headers
                .get(header::WWW_AUTHENTICATE)
                .map(|v| v.as_bytes()),
            Some(&b"Bearer"[..])
        );
        assert_eq!(answer.json()["error"], "unauthorized");
        let wrong = Request::builder()
            .method(method)
            .uri(uri)
            .header(header::AUTHORIZATION, "Bearer s3cre7")
            .body(Body::from(body))
            .expect("request");
        assert_eq!(
            send(serve::router(state.clone()), wrong).await.status,
            StatusCode::UNAUTHORIZED
        );
    }
    // Reads need no token.
    for uri in [
        "/healthz",
        "/api/stats",
        "/api/lut",
        "/api/camera",
        "/metrics",
        "/api/openapi.json",
        "/",
    ] {
        let answer = send(serve::router(state.clone()), req("GET", uri, "")).await;
        assert_eq!(answer.status, StatusCode::OK, "{uri}");
    }
    let right = Request::builder()
        .method("PUT")
        .uri("/api/lut")
        .header(header::AUTHORIZATION, "Bearer s3cret")
        .body(Body::from(lut))
        .expect("request");
    let answer = send(serve::router(state.clone()), right).await;
    answer.assert_ok();
    assert_eq!(answer.json()["applied"], true);
}

#[test]
fn binding_beyond_loopback_without_a_token_is_refused() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_kiln"))
        .args(["serve", "--addr", "0.0.0.0:0"])
        .env_remove("KILN_TOKEN")
        .output()
        .expect("run kiln");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("requires a token"));
}

#[tokio::test]
async fn a_65_cubed_text_cube_fits_the_body_limit_and_downloads_back() {
    let state = ok_state();
    let lut = scaled_lut(0.95, 65);
    let body = cube_bytes(&lut);
    assert!(
        body.len() < serve::limits::Limits::default().max_body_bytes,
        "{} bytes",
        body.len()
    );
    let request = Request::builder()
        .method("PUT")
        .uri("/api/lut")
        .header(header::CONTENT_TYPE, "application/x-cube")
        .body(Body::from(body))
        .expect("request");
    let answer = send(serve::router(state.clone()), request).await;
    answer.assert_ok();
    let json = answer.json();
    assert_eq!(json["size"], 65);
    assert_eq!(json["format"], "cube");
    assert_eq!(json["applied"], true);
    let id = json["id"].as_str().expect("id").to_string();
    assert!(json["frame"].as_u64().expect("frame") >= 1);
    assert!(json["latency_ms"].as_f64().expect("latency") >= 0.0);

    // The float EXR strip round-trips exactly: same content, same id.
    let exr = send(
        serve::router(state.clone()),
        req("GET", "/api/lut?format=exr", ""),
    )
    .await;
    assert_eq!(exr.status, StatusCode::OK);
    let back = lut_tools::formats::Format::Exr
        .read(&exr.body, "download")
        .expect("read back");
    assert_eq!(serve::engine::lut_id(&back), id);

    // A recipe: baked, swapped in, and served back.
    let recipe = lut_tools::Recipe::from_preset("uncharted2-blog").to_json();
    let answer = send(
        serve::router(state.clone()),
        req("PUT", "/api/recipe?size=9", recipe.clone()),
    )
    .await;
    answer.assert_ok();
    let json = answer.json();
    assert_eq!(json["size"], 9);
    assert!(json["bake_ms"].as_f64().is_some());
    let got = send(serve::router(state.clone()), req("GET", "/api/recipe", "")).await;
    assert_eq!(got.status, StatusCode::OK);
    assert_eq!(String::from_utf8_lossy(&got.body), recipe);
}

/// On a server of its own (the other tests' downloads must see their own uploads): PUTs
/// `bytes` as `content_type`, checks the answer names `format` and `size`, and GETs the LUT
/// back as `format`, checking its content type and file name ending.
async fn upload_then_download(
    bytes: Vec<u8>,
    content_type: &str,
    (format, size): (&str, u64),
    file_ending: &str,
) -> Answer {
    let state = &serve::build_state(&small(None)).expect("state");
    let request = Request::builder()
        .method("PUT")
        .uri("/api/lut")
        .header(header::CONTENT_TYPE, content_type)
        .body(Body::from(bytes))
        .expect("request");
    let answer = send(serve::router(state.clone()), request).await;
    answer.assert_ok();
    let json = answer.json();
    assert_eq!(
        (json["format"].as_str(), json["size"].as_u64()),
        (Some(format), Some(size))
    );
    let back = send(
        serve::router(state.clone()),
        req("GET", &format!("/api/lut?format={format}"), ""),
    )
    .await;
    back.assert_ok();
    assert_eq!(
        back.headers.get(header::CONTENT_TYPE).map(|v| v.as_bytes()),
        Some(content_type.as_bytes())
    );
    let disposition = back
        .headers
        .get(header::CONTENT_DISPOSITION)
        .expect("disposition");
    assert!(
        disposition
            .to_str()
            .expect("ascii")
            .ends_with(&format!("{file_ending}\"")),
        "{disposition:?}"
    );
    back
}

#[tokio::test]
async fn a_hald_clut_uploads_as_a_png_and_downloads_back() {
    let base = scaled_lut(0.9, 16);
    let unit =
        lut_tools::lut::Cube::new(16, [0.0; 3], [1.0; 3], base.cube.data().to_vec()).expect("cube");
    let hald = lut_tools::formats::Format::Hald
        .write(&lut_tools::Lut::new(unit), Default::default())
        .expect("hald");
    let back = upload_then_download(hald.clone(), "image/png", ("hald", 16), ".hald.png").await;
    // 16-bit codes read back to the same codes.
    assert_eq!(back.body, hald);
}

#[tokio::test]
async fn a_tiff_strip_uploads_as_image_tiff_and_downloads_back() {
    let tiff = lut_tools::formats::Format::Tiff
        .write(&scaled_lut(0.4, 9), Default::default())
        .expect("tiff");
    let back = upload_then_download(tiff.clone(), "image/tiff", ("tiff", 9), ".tif").await;
    // The same codes and domain come back.
    assert_eq!(back.body, tiff);
}

#[tokio::test]
async fn settings_give_the_page_lut_tools_bound_on_the_domain() {
    let settings = send(
        serve::router(ok_state().clone()),
        req("GET", "/api/settings", ""),
    )
    .await
    .json();
    assert_eq!(
        settings["domain_max_limit"],
        lut_tools::domain::INPUT_MAX_LIMIT
    );
    assert_eq!(settings["interpolation"], "tetrahedral");
}

#[tokio::test]
async fn documents_and_probes() {
    let state = ok_state();
    let health = send(serve::router(state.clone()), req("GET", "/healthz", "")).await;
    assert_eq!(health.status, StatusCode::OK);
    let doc = send(
        serve::router(state.clone()),
        req("GET", "/api/openapi.json", ""),
    )
    .await
    .json();
    for path in [
        "/healthz",
        "/api/lut",
        "/api/recipe",
        "/api/frame",
        "/api/events",
        "/api/camera",
        "/api/stats",
        "/metrics",
        "/api/frame/before",
        "/api/frame/next",
        "/api/identity",
        "/api/settings",
    ] {
        assert!(doc["paths"][path].is_object(), "{path} undocumented");
    }
    let metrics = send(serve::router(state.clone()), req("GET", "/metrics", "")).await;
    let text = String::from_utf8_lossy(&metrics.body);
    assert!(text.contains("# TYPE kiln_frame_ms summary"), "{text}");
    assert!(
        text.contains("kiln_reload_latency_ms_count{source=\"http\"}"),
        "{text}"
    );
    let page = send(serve::router(state.clone()), req("GET", "/", "")).await;
    assert_eq!(page.status, StatusCode::OK);
    assert_eq!(
        page.headers
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok()),
        Some("text/html; charset=utf-8")
    );
    // CORS is off unless asked for.
    let cross = Request::builder()
        .uri("/api/stats")
        .header(header::ORIGIN, "http://evil.example")
        .body(Body::empty())
        .expect("request");
    let answer = send(serve::router(state.clone()), cross).await;
    assert!(answer
        .headers
        .get(header::ACCESS_CONTROL_ALLOW_ORIGIN)
        .is_none());
}

/// A Resolve `.cube` with a 1D shaper reaches the frame: the GPU LUT pass runs the shaper.
#[tokio::test]
async fn a_lut_with_a_1d_shaper_is_applied() {
    let state = serve::build_state(&small(None)).expect("state");
    let shaper = format!("LUT_1D_SIZE 3\nLUT_3D_SIZE 2\n0 0 0\n0.7 0.7 0.7\n1 1 1\n{TWO_CUBED}");
    let answer = send(
        serve::router(state.clone()),
        req("PUT", "/api/lut?format=cube", shaper),
    )
    .await;
    answer.assert_ok();
    let json = answer.json();
    assert_eq!(json["applied"], true, "{json}");
    assert_eq!(
        state.live.current().meta.id,
        json["id"].as_str().expect("id")
    );
    assert!(state.live.current().lut.shaper.is_some());
}
