//! Reading input files safely: regular files only (a FIFO or a device is refused before it is
//! opened, so a FIFO cannot block and `/dev/zero` cannot fill the memory), with a size limit.

use std::io::Read;
use std::path::Path;

/// The size limit of scenario and URDF files [bytes] (4 MiB: the largest shipped file is a
/// few kB).
pub const MAX_INPUT_BYTES: u64 = 4 * 1024 * 1024;

/// Why an input file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The path exists but is not a regular file (a directory, FIFO, socket or device).
    #[error("not a regular file (it is a {kind})")]
    NotRegular {
        /// What it is: `directory`, `FIFO`, `socket`, `character device`, ...
        kind: &'static str,
    },
    /// The file is larger than the limit.
    #[error("the file is {size} bytes, above the limit of {limit} bytes")]
    TooLarge {
        /// Its size [bytes] (a lower bound if it grew while being read).
        size: u64,
        /// The limit [bytes].
        limit: u64,
    },
    /// The file is not UTF-8 text.
    #[error(
        "the file is not UTF-8 text: byte 0x{byte:02X} at line {line}, column {column} (save it as UTF-8)"
    )]
    NotUtf8 {
        /// The first byte that is not valid UTF-8.
        byte: u8,
        /// Its line, from 1.
        line: usize,
        /// Its column in characters, from 1.
        column: usize,
    },
    /// Any other I/O error (missing file, permission).
    #[error("{0}")]
    Io(#[from] std::io::Error),
}

/// What kind of file a metadata describes, for messages (`regular file`, `directory`, ...).
pub fn kind_of(ft: &std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            return "FIFO";
        }
        if ft.is_socket() {
            return "socket";
        }
        if ft.is_char_device() {
            return "character device";
        }
        if ft.is_block_device() {
            return "block device";
        }
    }
    if ft.is_dir() {
        "directory"
    } else if ft.is_symlink() {
        "symbolic link"
    } else if ft.is_file() {
        "regular file"
    } else {
        "special file"
    }
}

/// Why `path` is not a readable regular file (symbolic links followed), for messages: `no
/// such file` or `not a regular file (a directory)`; `None` if it is one.
pub fn not_a_file(path: &std::path::Path) -> Option<String> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_file() => None,
        Ok(m) => Some(format!(
            "not a regular file (a {})",
            kind_of(&m.file_type())
        )),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Some("no such file".into()),
        Err(e) => Some(format!("cannot read it: {e}")),
    }
}

/// Reads a regular file (symbolic links followed) of at most `limit` bytes. The path is
/// checked with `stat` before it is opened and the open file again with `fstat`, so a FIFO,
/// socket or device is refused without blocking and without reading from it.
pub fn read_input(path: &Path, limit: u64) -> Result<Vec<u8>, InputError> {
    let ft = std::fs::metadata(path)?.file_type();
    if !ft.is_file() {
        return Err(InputError::NotRegular { kind: kind_of(&ft) });
    }
    let f = std::fs::File::open(path)?;
    let meta = f.metadata()?;
    if !meta.file_type().is_file() {
        return Err(InputError::NotRegular {
            kind: kind_of(&meta.file_type()),
        });
    }
    if meta.len() > limit {
        return Err(InputError::TooLarge {
            size: meta.len(),
            limit,
        });
    }
    let mut buf = Vec::with_capacity(meta.len() as usize);
    f.take(limit.saturating_add(1)).read_to_end(&mut buf)?;
    if buf.len() as u64 > limit {
        return Err(InputError::TooLarge {
            size: buf.len() as u64,
            limit,
        });
    }
    Ok(buf)
}

/// [`read_input`] as UTF-8 text.
pub fn read_input_text(path: &Path, limit: u64) -> Result<String, InputError> {
    String::from_utf8(read_input(path, limit)?).map_err(|e| {
        let bytes = e.as_bytes();
        let at = e.utf8_error().valid_up_to();
        let (line, column) = utf8_place(bytes, at);
        InputError::NotUtf8 {
            byte: bytes[at],
            line,
            column,
        }
    })
}

/// Line and column (1-based, in characters) of byte `at`, the first that is not UTF-8.
pub fn utf8_place(bytes: &[u8], at: usize) -> (usize, usize) {
    // The valid prefix is UTF-8: count lines and characters in it.
    let before = std::str::from_utf8(&bytes[..at.min(bytes.len())]).unwrap_or_default();
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (
        before.matches('\n').count() + 1,
        before[line_start..].chars().count() + 1,
    )
}

/// The text of bytes that start with a UTF-16 byte-order mark (Windows editors write it):
/// `None` without one; with one, the text or why it is not UTF-16.
pub fn utf16_with_bom(bytes: &[u8]) -> Option<Result<String, String>> {
    let (be, body) = match bytes {
        [0xFF, 0xFE, body @ ..] => (false, body),
        [0xFE, 0xFF, body @ ..] => (true, body),
        _ => return None,
    };
    let bad = || "the file starts with a UTF-16 byte-order mark but is not UTF-16 text".to_owned();
    if body.len() % 2 != 0 {
        return Some(Err(bad()));
    }
    let units: Vec<u16> = body
        .chunks_exact(2)
        .map(|c| {
            if be {
                u16::from_be_bytes([c[0], c[1]])
            } else {
                u16::from_le_bytes([c[0], c[1]])
            }
        })
        .collect();
    Some(String::from_utf16(&units).map_err(|_| bad()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_latin1_byte_is_located_by_line_and_column() {
        let dir = std::env::temp_dir().join(format!("skidlab-io-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let p = dir.join("latin1.toml");
        // "é" in Latin-1 is the single byte 0xE9, on line 2 after "ab".
        std::fs::write(&p, b"x = 1\nab\xE9 = 2\n").expect("write");
        let e = read_input_text(&p, 1 << 20).expect_err("not UTF-8");
        assert_eq!(
            e.to_string(),
            "the file is not UTF-8 text: byte 0xE9 at line 2, column 3 (save it as UTF-8)"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn refuses_devices_directories_and_large_files() {
        assert!(matches!(
            read_input(Path::new("/dev/zero"), 10),
            Err(InputError::NotRegular {
                kind: "character device"
            })
        ));
        assert!(matches!(
            read_input(Path::new("/"), 10),
            Err(InputError::NotRegular { kind: "directory" })
        ));
        let p = std::env::temp_dir().join(format!("skidlab-core-io-{}", std::process::id()));
        std::fs::write(&p, b"0123456789").expect("write");
        assert!(matches!(
            read_input(&p, 9),
            Err(InputError::TooLarge { size: 10, limit: 9 })
        ));
        assert_eq!(read_input(&p, 10).expect("read"), b"0123456789");
        let _ = std::fs::remove_file(&p);
    }
}
