//! Writing a file so that a reader, a file watcher or a crash sees the old contents or the new,
//! never a part of them: the bytes go to a hidden temporary file in the target's folder, which
//! is synced, renamed over the target, and the folder synced so that the rename itself lasts.

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Replaces the file at `path` with `bytes`, atomically.
///
/// The temporary file is named `.NAME.XXXXXX.tmp` beside the target: a dotfile, so watchers that
/// skip hidden files (Kiln's among them) never see it, and in the same folder, so the rename
/// stays on one file system. A replaced file keeps its permission bits; a new one gets what
/// [`std::fs::write`] would give (0666 less the umask). A symbolic link is followed and its
/// target replaced, as `std::fs::write` does. Owner and extended attributes are not carried
/// over. A process killed mid-write leaves the old file in place and the temporary file behind.
///
/// Errors name `path`; an error from syncing the folder comes after the rename, when the new
/// contents are already in place.
pub fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    let target = follow_link(path)?;
    let dir = match target.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    };
    let name = target.file_name().ok_or_else(|| {
        Error::io(
            path,
            io::Error::new(io::ErrorKind::InvalidInput, "not a file name"),
        )
    })?;
    let prefix = format!(".{}.", name.to_string_lossy());
    let old = fs::metadata(&target).ok().filter(fs::Metadata::is_file);

    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        // tempfile's default is 0600; a LUT is usually read by other tools and users.
        builder.permissions(fs::Permissions::from_mode(0o666));
    }
    let mut file = builder.tempfile_in(dir).map_err(|e| {
        // tempfile's message names the random temporary path; name the folder instead.
        let cause = std::error::Error::source(&e).map_or(e.to_string(), ToString::to_string);
        Error::io(
            path,
            io::Error::new(
                e.kind(),
                format!(
                    "cannot create a temporary file in {}: {cause}",
                    dir.display()
                ),
            ),
        )
    })?;
    let failed = |e| Error::io(path, e);
    if let Some(old) = &old {
        file.as_file()
            .set_permissions(old.permissions())
            .map_err(failed)?;
    }
    file.write_all(bytes).map_err(failed)?;
    file.as_file().sync_all().map_err(failed)?;
    file.persist(&target).map_err(|e| failed(e.error))?;
    sync_dir(dir)
}

/// The file a symbolic link at `path` points to, or `path` itself: renaming onto the link would
/// replace the link rather than the file it names.
fn follow_link(path: &Path) -> Result<PathBuf> {
    match fs::symlink_metadata(path) {
        Ok(meta) if meta.file_type().is_symlink() => {
            fs::canonicalize(path).map_err(|e| Error::io(path, e))
        }
        _ => Ok(path.to_path_buf()),
    }
}

/// Syncs the folder so that the rename survives a power cut. Some file systems refuse to sync
/// a folder (EINVAL), a folder may be writable but not readable, and Windows cannot open one as
/// a file; the rename has happened either way, so those refusals are not errors.
fn sync_dir(dir: &Path) -> Result<()> {
    if cfg!(unix) {
        match fs::File::open(dir).and_then(|d| d.sync_all()) {
            Err(e)
                if !matches!(
                    e.kind(),
                    io::ErrorKind::InvalidInput
                        | io::ErrorKind::Unsupported
                        | io::ErrorKind::PermissionDenied
                ) =>
            {
                return Err(Error::io(dir, e));
            }
            _ => {}
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(dir)
            .expect("read_dir")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn replaces_the_contents_and_leaves_no_temporary_file() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("a.cube");
        write(&path, b"first").expect("create");
        assert_eq!(fs::read(&path).expect("read"), b"first");
        write(&path, b"second, longer").expect("replace");
        assert_eq!(fs::read(&path).expect("read"), b"second, longer");
        write(&path, b"3").expect("shorter");
        assert_eq!(fs::read(&path).expect("read"), b"3");
        assert_eq!(entries(dir.path()), ["a.cube"]);
    }

    #[test]
    fn a_missing_folder_is_an_error_that_names_it() {
        let dir = tempfile::tempdir().expect("tempdir");
        let missing = dir.path().join("no-such-folder");
        let path = missing.join("a.cube");
        let e = write(&path, b"x").expect_err("no folder");
        let message = e.to_string();
        assert!(
            matches!(&e, Error::Io { source, .. } if source.kind() == io::ErrorKind::NotFound),
            "{e:?}"
        );
        assert!(
            message.starts_with(&path.display().to_string())
                && message.contains(&format!("in {}:", missing.display())),
            "{message}"
        );
        assert!(entries(dir.path()).is_empty());
    }

    #[cfg(unix)]
    #[test]
    fn new_files_get_the_usual_mode_and_replaced_files_keep_theirs() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().expect("tempdir");
        let mode = |p: &Path| fs::metadata(p).expect("metadata").permissions().mode() & 0o7777;
        let plain = dir.path().join("plain");
        fs::write(&plain, b"x").expect("std write");
        let ours = dir.path().join("ours");
        write(&ours, b"x").expect("create");
        assert_eq!(
            mode(&ours),
            mode(&plain),
            "the umask applies as for fs::write"
        );
        assert_ne!(mode(&ours), 0o600, "not tempfile's private default");

        fs::set_permissions(&ours, fs::Permissions::from_mode(0o640)).expect("chmod");
        write(&ours, b"y").expect("replace");
        assert_eq!(mode(&ours), 0o640);
    }

    #[cfg(unix)]
    #[test]
    fn a_symbolic_link_stays_a_link_to_the_new_contents() {
        let dir = tempfile::tempdir().expect("tempdir");
        let real = dir.path().join("v3.cube");
        let link = dir.path().join("current.cube");
        fs::write(&real, b"old").expect("write");
        std::os::unix::fs::symlink(&real, &link).expect("symlink");
        write(&link, b"new").expect("through the link");
        assert!(fs::symlink_metadata(&link)
            .expect("link")
            .file_type()
            .is_symlink());
        assert_eq!(fs::read(&real).expect("read"), b"new");
        assert_eq!(entries(dir.path()), ["current.cube", "v3.cube"]);
    }
}
