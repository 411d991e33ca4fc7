//! Distance fields as files: PFM (grey `Pf`, little-endian, rows bottom-to-top, per the format) and
//! the 8-bit picture as PNG. Both writes are atomic.

use std::path::Path;

use super::{DistanceField, FieldError};
use crate::atomic_file::{AtomicOptions, write_atomic};
use crate::terrain::{MAX_SIDE, encode_grey_png};

/// The largest PFM read: a field of the largest map (one f32 a pixel) and room for its header.
const MAX_PFM_BYTES: u64 = (MAX_SIDE * MAX_SIDE * 4 + 4096) as u64;

impl DistanceField {
    /// The PFM bytes: header `Pf\n<w> <h>\n-1.0\n`, then f32 little-endian, bottom row first.
    pub fn encode_pfm(&self) -> Vec<u8> {
        let mut out = format!("Pf\n{} {}\n-1.0\n", self.width(), self.height()).into_bytes();
        out.reserve(self.values().len() * 4);
        for y in (0..self.height()).rev() {
            for x in 0..self.width() {
                out.extend_from_slice(&self.at(x, y).to_le_bytes());
            }
        }
        out
    }

    pub fn save_pfm(&self, path: &Path) -> Result<(), FieldError> {
        write_atomic(path, &self.encode_pfm(), AtomicOptions::default())
            .map_err(|cause| FieldError::Write { path: path.into(), cause })
    }

    /// Saves [`DistanceField::picture`] as an 8-bit grey PNG.
    pub fn save_picture_png(&self, path: &Path) -> Result<(), FieldError> {
        let png = encode_grey_png(self.width(), self.height(), &self.picture());
        write_atomic(path, &png, AtomicOptions::default())
            .map_err(|cause| FieldError::Write { path: path.into(), cause })
    }

    /// Reads a grey PFM written by any tool (either endianness). The saturation of the loaded field
    /// is the largest magnitude it holds.
    pub fn load_pfm(path: &Path) -> Result<DistanceField, FieldError> {
        let bytes = crate::capped_read::read_capped(path, MAX_PFM_BYTES, "a PFM field")
            .map_err(|cause| FieldError::Read { path: path.into(), cause })?;
        Self::decode_pfm(&bytes).map_err(|message| FieldError::BadPfm { path: path.into(), message })
    }

    pub fn decode_pfm(bytes: &[u8]) -> Result<DistanceField, String> {
        // Three whitespace-separated header tokens after the magic, then exactly one whitespace byte.
        let mut pos = 0;
        let mut token = || -> Result<String, String> {
            while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
                pos += 1;
            }
            let start = pos;
            while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
                pos += 1;
            }
            if start == pos {
                return Err("header ends early".into());
            }
            let t = String::from_utf8_lossy(&bytes[start..pos]).into_owned();
            pos += 1;
            Ok(t)
        };
        let magic = token()?;
        if magic != "Pf" {
            return Err(format!("magic is '{magic}', expected 'Pf' (grey)"));
        }
        let w: usize = token()?.parse().map_err(|e| format!("width: {e}"))?;
        let h: usize = token()?.parse().map_err(|e| format!("height: {e}"))?;
        let scale: f32 = token()?.parse().map_err(|e| format!("scale: {e}"))?;
        if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
            return Err(format!("size {w}x{h}; each side must be 1..={MAX_SIDE}"));
        }
        if !scale.is_finite() || scale == 0.0 {
            return Err(format!("scale {scale} is not a non-zero number"));
        }
        let data = &bytes[pos.min(bytes.len())..];
        if data.len() != w * h * 4 {
            return Err(format!("expected {} bytes of samples, found {}", w * h * 4, data.len()));
        }
        let little = scale < 0.0;
        let mut values = vec![0.0f32; w * h];
        let mut sat = 0.0f32;
        for (i, c) in data.chunks_exact(4).enumerate() {
            let b = [c[0], c[1], c[2], c[3]];
            let v = if little { f32::from_le_bytes(b) } else { f32::from_be_bytes(b) };
            let (x, row_from_bottom) = (i % w, i / w);
            values[(h - 1 - row_from_bottom) * w + x] = v;
            if v.is_finite() {
                sat = sat.max(v.abs());
            }
        }
        Ok(DistanceField::from_parts(w, h, values, sat))
    }
}
