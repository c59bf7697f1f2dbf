//! The number of joints, chosen at run time: the core is generic over `N`, the binding holds
//! one of the seven monomorphised sizes (1 to 7 joints) and matches on it once per call, at the
//! outermost level, so each per-period loop runs a single concrete size.

use cram_core::experiment::MAX_JOINTS;

use crate::errors::ConfigError;

/// `$body` with `const $n: usize` equal to `$joints`, for every size from 1 to 7; any other
/// count is a `ConfigError`. `$body` is compiled once per size.
macro_rules! with_joints {
    ($joints:expr, $n:ident => $body:expr) => {
        match $joints {
            1 => {
                const $n: usize = 1;
                $body
            }
            2 => {
                const $n: usize = 2;
                $body
            }
            3 => {
                const $n: usize = 3;
                $body
            }
            4 => {
                const $n: usize = 4;
                $body
            }
            5 => {
                const $n: usize = 5;
                $body
            }
            6 => {
                const $n: usize = 6;
                $body
            }
            7 => {
                const $n: usize = 7;
                $body
            }
            joints => Err($crate::sizes::joints_error(joints)),
        }
    };
}

/// An enum `$name` with one variant per size of `$ty<N>` (`J1` … `J7`), `From` each size, and
/// its joint count.
macro_rules! sized {
    ($(#[$meta:meta])* $name:ident, $ty:ident) => {
        $(#[$meta])*
        #[allow(clippy::large_enum_variant)] // one per object, matched once per call
        pub enum $name {
            J1($ty<1>),
            J2($ty<2>),
            J3($ty<3>),
            J4($ty<4>),
            J5($ty<5>),
            J6($ty<6>),
            J7($ty<7>),
        }
        sized!(@from $name, $ty, J1 1, J2 2, J3 3, J4 4, J5 5, J6 6, J7 7);
        impl $name {
            /// The number of joints.
            #[allow(dead_code)]
            pub fn joints(&self) -> usize {
                match self {
                    Self::J1(_) => 1,
                    Self::J2(_) => 2,
                    Self::J3(_) => 3,
                    Self::J4(_) => 4,
                    Self::J5(_) => 5,
                    Self::J6(_) => 6,
                    Self::J7(_) => 7,
                }
            }
        }
    };
    (@from $name:ident, $ty:ident, $($variant:ident $n:literal),+) => {
        $(impl From<$ty<$n>> for $name {
            fn from(value: $ty<$n>) -> Self {
                Self::$variant(value)
            }
        })+
    };
}

/// `$body` with `$x` bound to the value of whichever size `$value` (a `sized!` enum `$name`)
/// holds. `$body` is compiled once per size.
macro_rules! each_size {
    ($value:expr, $name:ident, $x:ident => $body:expr) => {
        match $value {
            $name::J1($x) => $body,
            $name::J2($x) => $body,
            $name::J3($x) => $body,
            $name::J4($x) => $body,
            $name::J5($x) => $body,
            $name::J6($x) => $body,
            $name::J7($x) => $body,
        }
    };
}

/// `$body` with `$a`, `$b` bound to the values of two `sized!` enums of the same size, or
/// `$otherwise` if their sizes differ.
macro_rules! each_size_pair {
    ($a_value:expr, $a_name:ident, $b_value:expr, $b_name:ident, $a:ident, $b:ident => $body:expr, $otherwise:expr) => {
        match ($a_value, $b_value) {
            ($a_name::J1($a), $b_name::J1($b)) => $body,
            ($a_name::J2($a), $b_name::J2($b)) => $body,
            ($a_name::J3($a), $b_name::J3($b)) => $body,
            ($a_name::J4($a), $b_name::J4($b)) => $body,
            ($a_name::J5($a), $b_name::J5($b)) => $body,
            ($a_name::J6($a), $b_name::J6($b)) => $body,
            ($a_name::J7($a), $b_name::J7($b)) => $body,
            _ => $otherwise,
        }
    };
}

pub(crate) use {each_size, each_size_pair, sized, with_joints};

/// The error for a joint count no size serves.
pub fn joints_error(joints: usize) -> pyo3::PyErr {
    ConfigError::new_err(format!("an arm of {joints} joints: cram drives arms of 1 to {MAX_JOINTS} joints"))
}
