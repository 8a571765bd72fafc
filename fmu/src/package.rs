//! Zip the FMU: `modelDescription.xml` and `binaries/linux64/halfcar.so`,
//! the library stripped of its symbol and debug tables (`strip
//! --strip-unneeded` keeps the dynamic symbols, every `fmi2*`): the
//! release build carries debug info (`debug = 1`), 7.6 MB of the 8.

use crate::description::{model_description, MODEL_IDENTIFIER};
use std::fs::File;
use std::io::{self, Write};
use std::path::Path;
use std::process::Command;
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipWriter};

/// What went into the FMU.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Packaged {
    /// Size of the library as built [bytes].
    pub built_bytes: u64,
    /// Size of the library in the FMU [bytes].
    pub packaged_bytes: u64,
    /// Whether it was stripped (`false` when no `strip` is installed).
    pub stripped: bool,
}

/// The library's bytes stripped by binutils' `strip --strip-unneeded`, or
/// `None` when `strip` is not installed.
pub fn stripped(library: &Path) -> io::Result<Option<Vec<u8>>> {
    let out = std::env::temp_dir().join(format!(
        "halfcar-fmu-strip-{}-{:?}.so",
        std::process::id(),
        std::thread::current().id()
    ));
    let status = match Command::new("strip")
        .arg("--strip-unneeded")
        .arg("-o")
        .arg(&out)
        .arg(library)
        .status()
    {
        Ok(status) => status,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e),
    };
    if !status.success() {
        return Err(io::Error::other(format!(
            "strip --strip-unneeded {} failed: {status}",
            library.display()
        )));
    }
    let bytes = std::fs::read(&out);
    let _ = std::fs::remove_file(&out);
    bytes.map(Some)
}

/// Write the FMU to `out`, taking the shared library from `library`
/// (the `libhalfcar_fmu.so` that cargo built), stripped if `strip` exists.
pub fn package(library: &Path, out: &Path) -> io::Result<Packaged> {
    let binary = std::fs::read(library)
        .map_err(|e| io::Error::new(e.kind(), format!("cannot read {}: {e}", library.display())))?;
    let built_bytes = binary.len() as u64;
    let (binary, stripped) = match stripped(library)? {
        Some(small) => (small, true),
        None => (binary, false),
    };
    let mut zip = ZipWriter::new(File::create(out)?);
    let options = SimpleFileOptions::default().compression_method(CompressionMethod::Deflated);
    zip.start_file("modelDescription.xml", options)
        .map_err(io::Error::other)?;
    zip.write_all(model_description().as_bytes())?;
    zip.add_directory("binaries/", options)
        .map_err(io::Error::other)?;
    zip.add_directory("binaries/linux64/", options)
        .map_err(io::Error::other)?;
    zip.start_file(format!("binaries/linux64/{MODEL_IDENTIFIER}.so"), options)
        .map_err(io::Error::other)?;
    zip.write_all(&binary)?;
    zip.finish().map_err(io::Error::other)?;
    Ok(Packaged {
        built_bytes,
        packaged_bytes: binary.len() as u64,
        stripped,
    })
}
