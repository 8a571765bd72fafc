//! Zip the FMU: `modelDescription.xml` and `binaries/linux64/halfcar.so`.

use crate::description::{model_description, MODEL_IDENTIFIER};
use std::fs::File;
use std::io::{self, Write};
use std::path::Path;
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipWriter};

/// Write the FMU to `out`, taking the shared library from `library`
/// (the `libhalfcar_fmu.so` that cargo built).
pub fn package(library: &Path, out: &Path) -> io::Result<()> {
    let binary = std::fs::read(library)
        .map_err(|e| io::Error::new(e.kind(), format!("cannot read {}: {e}", library.display())))?;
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
    Ok(())
}
