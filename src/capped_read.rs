//! Reading an input file whole with a cap on its size, shared by every loader (stage scripts,
//! templates, wall PNGs, PFM fields, the editor's own files). The cap holds for the bytes read,
//! not only for the size the file system reports, so a device or pipe that does not end
//! (`/dev/zero`, a FIFO) is refused at the cap instead of read until memory runs out. It owns
//! only the reading, not what the bytes mean.

use std::fs::File;
use std::io::{self, Read};
use std::path::Path;

/// The bytes of `path`, at most `max` of them; more is an error of kind
/// [`io::ErrorKind::FileTooLarge`] whose message names the limit and `what` it is for.
pub fn read_capped(path: &Path, max: u64, what: &str) -> io::Result<Vec<u8>> {
    let too_large =
        || io::Error::new(io::ErrorKind::FileTooLarge, format!("more than the {max}-byte limit for {what}"));
    let f = File::open(path)?;
    // A regular file says its size: refuse it before reading any of it.
    if f.metadata().is_ok_and(|m| m.is_file() && m.len() > max) {
        return Err(too_large());
    }
    let mut bytes = Vec::new();
    f.take(max.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max {
        return Err(too_large());
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_within_the_cap_is_read_whole_and_one_over_it_is_refused() {
        let d = std::env::temp_dir().join(format!("caldera-capped-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("f");
        std::fs::write(&p, b"0123456789").unwrap();
        assert_eq!(read_capped(&p, 10, "a test").unwrap(), b"0123456789");
        let e = read_capped(&p, 9, "a test").expect_err("read past the cap");
        assert_eq!(e.kind(), io::ErrorKind::FileTooLarge);
        assert!(e.to_string().contains("9-byte limit for a test"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[cfg(unix)]
    #[test]
    fn a_stream_is_capped_by_what_it_sends_not_by_its_reported_size() {
        // A pipe reports a size of 0. Its writer sends a little more than the cap and ends, so a
        // reader without the cap gets it all and fails the test instead of running forever.
        let d = std::env::temp_dir().join(format!("caldera-capped-fifo-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let fifo = d.join("fifo");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        assert!(made.is_ok_and(|s| s.success()), "mkfifo failed");
        let writer = {
            let fifo = fifo.clone();
            std::thread::spawn(move || {
                use std::io::Write;
                let mut f = std::fs::OpenOptions::new().write(true).open(&fifo).expect("open the fifo");
                // The reader may stop early and close: a broken pipe then is the expected end.
                let _ = f.write_all(&vec![0u8; (1 << 16) + 100]);
            })
        };
        let e = read_capped(&fifo, 1 << 16, "a test").expect_err("read past the cap");
        assert_eq!(e.kind(), io::ErrorKind::FileTooLarge);
        writer.join().expect("writer");
        let _ = std::fs::remove_dir_all(&d);
    }
}
