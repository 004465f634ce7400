//! NumPy `.npy` files (format version 1.0): a magic string, a Python-literal header with
//! dtype, order and shape, padded so the data starts at a multiple of 64 bytes, then the
//! array in C order, little-endian. Written atomically; [`NpyWriter`] streams the data
//! (a render's transient, tile by tile) and checks that exactly the announced number of
//! elements arrived.

use std::path::Path;

use crate::atomic::AtomicFile;
use crate::{OutputError, write_atomic};

/// The header of a C-order array of `descr` (`"<f4"`, `"<f8"`) and `shape`.
pub fn npy_header(descr: &str, shape: &[usize]) -> Vec<u8> {
    let dims = match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {dims}, }}");
    // magic (6) + version (2) + header length (2) + dict + '\n' ≡ 0 (mod 64).
    while (10 + dict.len() + 1) % 64 != 0 {
        dict.push(' ');
    }
    dict.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

/// Writes a whole f64 array.
pub fn write_npy_f64(
    path: impl AsRef<Path>,
    shape: &[usize],
    data: &[f64],
) -> Result<(), OutputError> {
    let path = path.as_ref();
    if shape.iter().product::<usize>() != data.len() {
        return Err(OutputError::invalid(
            path,
            format!("shape {shape:?} does not hold {} values", data.len()),
        ));
    }
    write_atomic(path, |w| {
        use std::io::Write;
        w.write_all(&npy_header("<f8", shape))?;
        for x in data {
            w.write_all(&x.to_le_bytes())?;
        }
        Ok(())
    })
}

/// An f32 `.npy` file written piece by piece in C order.
pub struct NpyWriter {
    file: AtomicFile,
    remaining: usize,
}

impl NpyWriter {
    pub fn create(path: impl AsRef<Path>, shape: &[usize]) -> Result<Self, OutputError> {
        let mut file = AtomicFile::create(path)?;
        file.write_all(&npy_header("<f4", shape))?;
        Ok(Self {
            file,
            remaining: shape.iter().product(),
        })
    }

    pub fn write(&mut self, data: &[f32]) -> Result<(), OutputError> {
        if data.len() > self.remaining {
            return Err(OutputError::invalid(
                self.file.path(),
                format!(
                    "{} values more than the shape holds",
                    data.len() - self.remaining
                ),
            ));
        }
        self.remaining -= data.len();
        let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.file.write_all(&bytes)
    }

    /// Commits the file; an error (and no file) if values are missing.
    pub fn finish(self) -> Result<(), OutputError> {
        if self.remaining != 0 {
            return Err(OutputError::invalid(
                self.file.path(),
                format!("{} values missing", self.remaining),
            ));
        }
        self.file.commit()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_is_aligned_and_names_dtype_and_shape() {
        let h = npy_header("<f4", &[3, 4, 65, 2]);
        assert_eq!(h.len() % 64, 0);
        assert_eq!(&h[..8], b"\x93NUMPY\x01\x00");
        let len = u16::from_le_bytes([h[8], h[9]]) as usize;
        assert_eq!(len + 10, h.len());
        let dict = std::str::from_utf8(&h[10..]).unwrap();
        assert!(
            dict.starts_with("{'descr': '<f4', 'fortran_order': False, 'shape': (3, 4, 65, 2), }")
        );
        assert!(dict.ends_with('\n'));
        assert!(
            std::str::from_utf8(&npy_header("<f8", &[7])[10..])
                .unwrap()
                .contains("'shape': (7,)")
        );
    }

    #[test]
    fn streamed_file_holds_the_data_and_incomplete_files_never_appear() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.npy");
        let mut w = NpyWriter::create(&path, &[2, 3]).unwrap();
        w.write(&[1.0, 2.0]).unwrap();
        w.write(&[3.0, 4.0, 5.0, 6.5]).unwrap();
        assert!(w.write(&[7.0]).is_err());
        w.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let start = 10 + u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!(start % 64, 0);
        let data: Vec<f32> = bytes[start..]
            .chunks(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(data, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.5]);

        let partial = dir.path().join("p.npy");
        let mut w = NpyWriter::create(&partial, &[4]).unwrap();
        w.write(&[1.0]).unwrap();
        assert!(w.finish().is_err());
        assert!(!partial.exists());
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            1,
            "no temporary files left"
        );

        let f = dir.path().join("o.npy");
        write_npy_f64(&f, &[1, 2], &[0.5, -1.0]).unwrap();
        let bytes = std::fs::read(&f).unwrap();
        let start = 10 + u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!(bytes.len(), start + 16);
        assert_eq!(
            f64::from_le_bytes(bytes[start + 8..].try_into().unwrap()),
            -1.0
        );
    }
}
