//! `--watch`: a path created later, saves by atomic rename, a file still being written, a file
//! that never parses, deletion (the last good LUT stays), and a watched folder.

mod common;

use std::path::Path;
use std::time::Duration;

use common::{cube_bytes, scaled_lut, EventReader, TestServer};
use server::serve::engine::lut_id;

const WAIT: Duration = Duration::from_secs(10);

fn watching(path: &Path) -> TestServer {
    let mut args = TestServer::small();
    args.watch = Some(path.to_path_buf());
    args.debounce_ms = 20;
    args.watch_timeout_ms = 600;
    TestServer::start(args)
}

/// Writes `bytes` to a temporary file beside `path` and renames it over `path`.
fn save_by_rename(path: &Path, bytes: &[u8]) {
    let tmp = path.with_file_name(format!(
        ".{}.tmp",
        path.file_name().and_then(|n| n.to_str()).expect("name")
    ));
    std::fs::write(&tmp, bytes).expect("write temp");
    std::fs::rename(&tmp, path).expect("rename");
}

fn expect_lut(events: &mut EventReader, id: &str) -> serde_json::Value {
    let event = events
        .wait_until(WAIT, |e| e.name == "lut" || e.name == "error")
        .unwrap_or_else(|| panic!("no lut event for {id}"));
    assert_eq!(event.name, "lut", "{:?}", event.data);
    assert_eq!(event.data["id"], id, "{:?}", event.data);
    assert_eq!(event.data["source"], "watch");
    let latency = event.data["latency_ms"].as_f64().expect("latency");
    assert!((0.0..5000.0).contains(&latency), "{latency}");
    event.data
}

#[test]
fn a_watched_file_reloads_through_every_kind_of_save() {
    let dir = tempfile::tempdir().expect("tempdir");
    // The folder does not exist yet.
    let path = dir.path().join("later").join("grade.cube");
    let server = watching(&path);
    let mut events = server.events();
    let startup = server.stats()["lut"]["id"]
        .as_str()
        .expect("id")
        .to_string();

    // Created later, by an atomic rename.
    std::fs::create_dir(path.parent().expect("parent")).expect("mkdir");
    let a = scaled_lut(0.6, 9);
    save_by_rename(&path, &cube_bytes(&a));
    let event = expect_lut(&mut events, &lut_id(&a));
    assert!(event["path"]
        .as_str()
        .expect("path")
        .ends_with("grade.cube"));

    // Saved again by rename.
    let b = scaled_lut(0.7, 9);
    save_by_rename(&path, &cube_bytes(&b));
    expect_lut(&mut events, &lut_id(&b));

    // Written in two halves with a pause longer than the debounce: retried until it parses,
    // with no error in between.
    let c = scaled_lut(0.8, 9);
    let bytes = cube_bytes(&c);
    let (first, second) = bytes.split_at(bytes.len() / 2);
    {
        use std::io::Write;
        let mut file = std::fs::File::create(&path).expect("create");
        file.write_all(first).expect("first half");
        file.flush().expect("flush");
        std::thread::sleep(Duration::from_millis(200));
        file.write_all(second).expect("second half");
    }
    expect_lut(&mut events, &lut_id(&c));

    // Never parses: an error after the timeout, and the LUT stays.
    std::fs::write(&path, b"LUT_3D_SIZE 2\nthis is not a lut\n").expect("write junk");
    let error = events.wait_for("error", WAIT).expect("an error event");
    assert_eq!(error.data["source"], "watch");
    assert!(error.data["message"]
        .as_str()
        .expect("message")
        .contains("grade.cube"));
    let stats = server.stats();
    assert_eq!(stats["lut"]["id"], lut_id(&c).as_str());
    assert!(stats["last_watch_error"].is_string());
    assert!(stats["watch"]
        .as_str()
        .expect("watch")
        .ends_with("grade.cube"));

    // Deleted: announced, and the last good LUT stays.
    std::fs::remove_file(&path).expect("remove");
    let removed = events
        .wait_until(WAIT, |e| e.name == "watch" && e.data["change"] == "removed")
        .expect("a removed event");
    assert!(removed.data["path"]
        .as_str()
        .expect("path")
        .ends_with("grade.cube"));
    assert_eq!(server.stats()["lut"]["id"], lut_id(&c).as_str());

    // Back again.
    let d = scaled_lut(0.9, 9);
    std::fs::write(&path, cube_bytes(&d)).expect("write");
    expect_lut(&mut events, &lut_id(&d));
    assert_ne!(startup, lut_id(&d));
    assert!(server.stats()["reload_ms"]["watch"]["count"].as_u64() >= Some(4));
}

#[test]
fn a_watched_folder_loads_any_lut_file_in_it_and_nothing_else() {
    let dir = tempfile::tempdir().expect("tempdir");
    let server = watching(dir.path());
    let mut events = server.events();
    // Not LUT files: ignored.
    std::fs::write(dir.path().join("notes.txt"), b"hello").expect("write");
    std::fs::write(
        dir.path().join(".hidden.cube"),
        cube_bytes(&scaled_lut(0.3, 5)),
    )
    .expect("write");
    let a = scaled_lut(0.65, 5);
    save_by_rename(&dir.path().join("look.cube"), &cube_bytes(&a));
    expect_lut(&mut events, &lut_id(&a));
    let b = scaled_lut(0.75, 5);
    let clf = lut_tools::formats::Format::Clf
        .write(&b, Default::default())
        .expect("clf");
    std::fs::write(dir.path().join("other.clf"), clf).expect("write");
    expect_lut(&mut events, &lut_id(&b));
}
