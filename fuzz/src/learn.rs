//! The learn files target: [`run_learn`].

use morphwatt::learn::layers::SCALAR_COUNT;
use morphwatt::learn::model::{Batch, Model};
use morphwatt::learn::npy;
use morphwatt::learn::store::Manifest;
use morphwatt::Error;

/// The first byte picks the reader of the rest: 0 a model file
/// (`Model::from_bytes`), 1 a data set manifest (`Manifest::from_bytes`),
/// 2-4 an npy array of masks (u8, 3 axes), scalars (f32, 14 columns) or
/// labels (f64, 2 columns). Each may fail only with `InvalidArgument` or
/// `Parse` (never `Internal`, never a panic or an allocation the bytes do
/// not justify); a model that loads predicts one blank layer of its own
/// resolution (when at most 64) without panicking.
pub fn run_learn(data: &[u8]) {
    let Some((&kind, rest)) = data.split_first() else {
        return;
    };
    let allowed = |e: &Error| matches!(e, Error::InvalidArgument(_) | Error::Parse { .. });
    match kind % 5 {
        0 => match Model::from_bytes(rest, "<fuzz>") {
            Ok(m) => {
                let r = m.meta.frame.resolution;
                if r <= 64 {
                    let masks = vec![0u8; r * r];
                    let scalars = vec![0f32; SCALAR_COUNT];
                    let _ = m.predict(&Batch {
                        resolution: r,
                        masks: &masks,
                        scalars: &scalars,
                    });
                }
            }
            Err(e) => assert!(allowed(&e), "unexpected error: {e}"),
        },
        1 => {
            if let Err(e) = Manifest::from_bytes(rest, "<fuzz>") {
                assert!(allowed(&e), "unexpected error: {e}");
            }
        }
        2 => {
            if let Err(e) = npy::from_bytes::<u8>(rest, "<fuzz>", &[None, None, None]) {
                assert!(allowed(&e), "unexpected error: {e}");
            }
        }
        3 => {
            if let Err(e) = npy::from_bytes::<f32>(rest, "<fuzz>", &[None, Some(SCALAR_COUNT)]) {
                assert!(allowed(&e), "unexpected error: {e}");
            }
        }
        _ => {
            if let Err(e) = npy::from_bytes::<f64>(rest, "<fuzz>", &[None, Some(2)]) {
                assert!(allowed(&e), "unexpected error: {e}");
            }
        }
    }
}
