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
    #[error("the file is not UTF-8 text: {0}")]
    NotUtf8(std::string::FromUtf8Error),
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
    String::from_utf8(read_input(path, limit)?).map_err(InputError::NotUtf8)
}

#[cfg(test)]
mod tests {
    use super::*;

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
