//! Captures: HDR frames from the user's own engine, in linear scene-referred light, graded in
//! place of the built-in scene (`kiln render --image`, `kiln serve --image`). A capture is one
//! EXR, or a folder of them played in name order.

use std::path::{Path, PathBuf};

use lut_tools::image_io::read_image;

use crate::KilnError;

/// One capture frame: its size and linear RGB, top row first.
#[derive(Debug, Clone)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<[f32; 3]>,
}

/// The frames of a capture: one file, or the `.exr` files of a folder in name order.
#[derive(Debug, Clone)]
pub struct Capture {
    pub files: Vec<PathBuf>,
}

impl Capture {
    pub fn open(path: &Path) -> Result<Self, KilnError> {
        let files = if path.is_dir() {
            let entries = std::fs::read_dir(path)
                .map_err(|e| KilnError::Input(format!("{}: {e}", path.display())))?;
            let mut files: Vec<PathBuf> = entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_file() && is_exr(p))
                .collect();
            files.sort();
            if files.is_empty() {
                return Err(KilnError::Input(format!(
                    "{}: the folder holds no .exr capture",
                    path.display()
                )));
            }
            files
        } else {
            vec![path.to_path_buf()]
        };
        Ok(Self { files })
    }

    /// The size every frame must have: the first frame's.
    pub fn size(&self) -> Result<(u32, u32), KilnError> {
        let first = load(&self.files[0])?;
        Ok((first.width, first.height))
    }
}

fn is_exr(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"))
}

/// Reads one capture frame: a float EXR of linear light whose every value is finite.
pub fn load(path: &Path) -> Result<Frame, KilnError> {
    if !is_exr(path) {
        return Err(KilnError::Input(format!(
            "{}: a capture is a linear, scene-referred .exr (a PNG or JPEG is already display-referred)",
            path.display()
        )));
    }
    let image = read_image(path)?;
    let (width, height) = (image.width as u32, image.height as u32);
    renderer::renderer::check_size(width, height)
        .map_err(|e| KilnError::Input(format!("{}: {e}", path.display())))?;
    if let Some(i) = image
        .pixels
        .iter()
        .position(|p| !p.iter().all(|v| v.is_finite()))
    {
        return Err(KilnError::Input(format!(
            "{}: pixel ({}, {}) is not finite",
            path.display(),
            i % image.width,
            i / image.width
        )));
    }
    Ok(Frame {
        width,
        height,
        pixels: image.pixels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use lut_tools::image_io::{write_image, RgbImage};

    fn exr(path: &Path, pixels: Vec<[f32; 3]>, width: usize) {
        let height = pixels.len() / width;
        let image = RgbImage {
            width,
            height,
            pixels,
            alpha: None,
        };
        write_image(path, &image).expect("write");
    }

    #[test]
    fn a_capture_is_a_finite_exr_or_a_folder_of_them_in_name_order() {
        let dir = tempfile::tempdir().expect("tempdir");
        exr(&dir.path().join("b.exr"), vec![[0.5, 1.0, 2.0]; 8], 4);
        exr(&dir.path().join("a.exr"), vec![[0.25; 3]; 8], 4);
        std::fs::write(dir.path().join("notes.txt"), "not a frame").expect("write");
        let capture = Capture::open(dir.path()).expect("folder");
        let names: Vec<_> = capture
            .files
            .iter()
            .map(|p| p.file_name().and_then(|n| n.to_str()).unwrap_or(""))
            .collect();
        assert_eq!(names, ["a.exr", "b.exr"]);
        assert_eq!(capture.size().expect("size"), (4, 2));
        let frame = load(&capture.files[1]).expect("frame");
        assert_eq!(frame.pixels[3], [0.5, 1.0, 2.0]);

        let mut bad = vec![[0.1f32; 3]; 8];
        bad[6][1] = f32::INFINITY;
        exr(&dir.path().join("inf.exr"), bad, 4);
        let e = load(&dir.path().join("inf.exr")).expect_err("inf");
        assert!(e.to_string().contains("pixel (2, 1) is not finite"), "{e}");
        let e = load(&dir.path().join("notes.txt")).expect_err("not an EXR");
        assert!(e.to_string().contains("scene-referred .exr"), "{e}");
        let empty = tempfile::tempdir().expect("tempdir");
        assert!(Capture::open(empty.path()).is_err());
    }
}
