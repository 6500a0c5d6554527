//! C enums: a `#[repr(u32)]` Rust enum, written out in full where cbindgen
//! reads it, and [`c_enum!`] beside it generating `TryFrom<u32>` (C passes
//! the code as `uint32_t`: an unknown value must be an error, never an
//! invalid Rust enum) with an error that names the valid values.

/// A `uint32_t` that is none of a C enum's values (the `TryFrom<u32>`
/// error of every C enum; crate-internal, the module is private).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BadEnum {
    /// The code given.
    pub value: u32,
    /// The enum's C name (`MwMorphMethod`).
    pub type_name: &'static str,
    /// Its values: C name and code.
    pub valid: &'static [(&'static str, u32)],
}

impl BadEnum {
    /// "`what` = 7 is not an MwMorphMethod: MW_MORPH_LAPLACIAN (0), MW_MORPH_ARAP (1)".
    pub(crate) fn describe(&self, what: &str) -> String {
        let list: Vec<String> = self
            .valid
            .iter()
            .map(|(name, code)| format!("{name} ({code})"))
            .collect();
        format!(
            "{what} = {} is not an {}: {}",
            self.value,
            self.type_name,
            list.join(", ")
        )
    }
}

/// `c_enum!(MwX { MW_X_A, MW_X_B })` for a `#[repr(u32)] enum MwX` written
/// above it: `TryFrom<u32>` (error [`BadEnum`]) and `MwX::VALUES`. The list
/// must name every variant: the generated exhaustive `name()` match fails to
/// compile otherwise.
macro_rules! c_enum {
    ($ty:ident { $($v:ident),+ $(,)? }) => {
        impl $ty {
            /// Every value with its C name, in declaration order.
            #[allow(dead_code)]
            pub(crate) const VALUES: &'static [(&'static str, u32)] =
                &[$((stringify!($v), $ty::$v as u32)),+];

            /// The C name of the value.
            #[allow(dead_code)]
            pub(crate) fn name(self) -> &'static str {
                match self {
                    $($ty::$v => stringify!($v)),+
                }
            }
        }

        impl TryFrom<u32> for $ty {
            type Error = $crate::ffi::cenum::BadEnum;
            fn try_from(code: u32) -> Result<Self, Self::Error> {
                $(if code == $ty::$v as u32 {
                    return Ok($ty::$v);
                })+
                Err($crate::ffi::cenum::BadEnum {
                    value: code,
                    type_name: stringify!($ty),
                    valid: $ty::VALUES,
                })
            }
        }
    };
}

pub(crate) use c_enum;

#[cfg(test)]
mod tests {
    use super::super::{MwInfillPattern, MwMorphMethod};

    #[test]
    fn codes_decode_and_bad_ones_name_every_value() {
        assert_eq!(MwMorphMethod::try_from(1), Ok(MwMorphMethod::MW_MORPH_ARAP));
        for &(name, code) in MwInfillPattern::VALUES {
            assert_eq!(MwInfillPattern::try_from(code).unwrap().name(), name);
        }
        let e = MwInfillPattern::try_from(9).unwrap_err();
        assert_eq!(
            e.describe("settings.pattern"),
            "settings.pattern = 9 is not an MwInfillPattern: MW_INFILL_LINES (0), \
             MW_INFILL_GRID (1), MW_INFILL_TRIANGLES (2), MW_INFILL_TRIHEXAGON (3)"
        );
    }
}
