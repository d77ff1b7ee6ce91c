//! Python bindings of gastric-mill: the extension module `gastric_mill._core`
//! of the Python package (crates/gastric-mill-py/python/gastric_mill), built
//! by maturin with the `python` feature. Without that feature the crate is
//! empty, so that the workspace builds and tests with no Python installed.
//!
//! What it exposes: `Model` (the shipped model or a model file, with the
//! sweeps' config paths as overrides), and its runs of a burst pattern, a
//! spike CSV or a table of spike times, returned as NumPy arrays with the
//! summary and cycles as JSON (the Python layer turns them into dicts). The
//! GIL is released during a run; Ctrl-C stops it within 0.1 s of wall time
//! and raises KeyboardInterrupt. Errors are Python exceptions carrying the
//! library's file/key/rule message, one ValueError subclass per class.

#[cfg(feature = "python")]
mod py;
