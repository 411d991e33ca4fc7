//! Wall bitmaps as PNG files, per the contract: any colour type is read, a pixel is wall where its
//! grey value is >= 128 (alpha composited on black). Saving writes 8-bit grey with one level per
//! terrain material, so materials survive a round trip.

use std::io::Cursor;
use std::path::Path;

use super::{TerrainError, WallMap, material};
use crate::atomic_file::{AtomicOptions, write_atomic};

/// Files bigger than this are refused before decoding (a 8192² grey PNG is far smaller).
const MAX_FILE_BYTES: u64 = 256 << 20;

impl WallMap {
    /// Reads a wall bitmap from a PNG file.
    pub fn load_png(path: &Path) -> Result<WallMap, TerrainError> {
        let meta = std::fs::metadata(path).map_err(|cause| TerrainError::Read { path: path.into(), cause })?;
        if meta.len() > MAX_FILE_BYTES {
            return Err(TerrainError::BadImage {
                path: path.into(),
                message: format!("file is {} bytes, more than the {} allowed", meta.len(), MAX_FILE_BYTES),
            });
        }
        let bytes = crate::capped_read::read_capped(path, MAX_FILE_BYTES, "a wall PNG")
            .map_err(|cause| TerrainError::Read { path: path.into(), cause })?;
        Self::decode_png(&bytes).map_err(|e| match e {
            TerrainError::Decode { message, .. } => TerrainError::Decode { path: path.into(), message },
            TerrainError::Size { width, height, max } => TerrainError::BadImage {
                path: path.into(),
                message: format!("image is {width}x{height}; each side must be 1..={max}"),
            },
            other => other,
        })
    }

    /// Decodes PNG bytes (errors carry an empty path; [`WallMap::load_png`] fills it in).
    pub fn decode_png(bytes: &[u8]) -> Result<WallMap, TerrainError> {
        let decode_err =
            |e: png::DecodingError| TerrainError::Decode { path: Default::default(), message: e.to_string() };
        let mut decoder = png::Decoder::new(Cursor::new(bytes));
        decoder.set_transformations(png::Transformations::normalize_to_color8());
        let mut reader = decoder.read_info().map_err(decode_err)?;
        let (w, h) = (reader.info().width as usize, reader.info().height as usize);
        if w == 0 || h == 0 || w > super::MAX_SIDE || h > super::MAX_SIDE {
            return Err(TerrainError::Size { width: w, height: h, max: super::MAX_SIDE });
        }
        let size = reader
            .output_buffer_size()
            .ok_or_else(|| TerrainError::Decode { path: Default::default(), message: "image too large".into() })?;
        let mut buf = vec![0u8; size];
        let info = reader.next_frame(&mut buf).map_err(decode_err)?;
        let (color, _) = reader.output_color_type();
        let channels = color.samples();
        let stride = info.line_size;
        let mut cells = vec![material::FREE; w * h];
        for y in 0..h {
            let line = &buf[y * stride..y * stride + w * channels];
            for (x, cell) in cells[y * w..(y + 1) * w].iter_mut().enumerate() {
                let p = &line[x * channels..(x + 1) * channels];
                *cell = material::from_png_grey(grey_of(color, p));
            }
        }
        WallMap::from_cells(w, h, cells)
    }

    /// Encodes as an 8-bit grey PNG.
    pub fn encode_png(&self) -> Vec<u8> {
        let grey: Vec<u8> = self.cells().iter().map(|&c| material::png_grey(c)).collect();
        encode_grey_png(self.width(), self.height(), &grey)
    }

    /// Saves as an 8-bit grey PNG, atomically.
    pub fn save_png(&self, path: &Path) -> Result<(), TerrainError> {
        write_atomic(path, &self.encode_png(), AtomicOptions::default())
            .map_err(|cause| TerrainError::Write { path: path.into(), cause })
    }
}

/// Grey value of one 8-bit pixel: Rec. 601 luma, alpha composited on black.
fn grey_of(color: png::ColorType, p: &[u8]) -> u8 {
    let luma = |r: u8, g: u8, b: u8| ((299 * r as u32 + 587 * g as u32 + 114 * b as u32 + 500) / 1000) as u8;
    let over_black = |v: u8, a: u8| ((v as u32 * a as u32 + 127) / 255) as u8;
    match color {
        png::ColorType::Grayscale => p[0],
        png::ColorType::GrayscaleAlpha => over_black(p[0], p[1]),
        png::ColorType::Rgb => luma(p[0], p[1], p[2]),
        png::ColorType::Rgba => over_black(luma(p[0], p[1], p[2]), p[3]),
        // normalize_to_color8 expands palettes, so this arm only sees already-expanded data.
        png::ColorType::Indexed => p[0],
    }
}

/// Encodes an 8-bit grey image. Writing to a `Vec` cannot fail for valid sizes.
pub fn encode_grey_png(width: usize, height: usize, grey: &[u8]) -> Vec<u8> {
    encode_png_bytes(width, height, grey, png::ColorType::Grayscale)
}

/// Encodes an 8-bit RGBA image.
pub fn encode_rgba_png(width: usize, height: usize, rgba: &[u8]) -> Vec<u8> {
    encode_png_bytes(width, height, rgba, png::ColorType::Rgba)
}

fn encode_png_bytes(width: usize, height: usize, data: &[u8], color: png::ColorType) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width as u32, height as u32);
        enc.set_color(color);
        enc.set_depth(png::BitDepth::Eight);
        // Sizes come from validated maps and frames; an encoder error here is a bug, not user input.
        let mut writer = enc.write_header().expect("PNG header for a validated size");
        writer.write_image_data(data).expect("PNG data of the declared size");
    }
    out
}
