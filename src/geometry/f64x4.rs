//! Four f64 lanes with the handful of operations the leaves' batched ray tests need: two SSE2
//! registers on x86_64 (SSE2 is part of that architecture's baseline), plain arrays elsewhere.
//!
//! Each operation is IEEE arithmetic lane by lane, so both forms give the same bits as the
//! scalar expression would. The compiler does not pair the lanes of such loops by itself here
//! (callgrind counted the array form at the scalar code's instructions), hence the intrinsics.

use std::ops::{Add, BitAnd, Div, Mul, Sub};

#[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
mod imp {
    use std::arch::x86_64::*;

    #[derive(Debug, Clone, Copy)]
    pub struct Lanes(pub [__m128d; 2]);
    #[derive(Debug, Clone, Copy)]
    pub struct Mask(pub [__m128d; 2]);

    // SAFETY (every `unsafe` below): the intrinsics need SSE2, which this module is compiled
    // only with (the cfg above); the transmutes are between plain-data types of equal size.
    pub fn from_array(a: [f64; 4]) -> Lanes {
        Lanes(unsafe { std::mem::transmute::<[f64; 4], [__m128d; 2]>(a) })
    }
    pub fn to_array(a: Lanes) -> [f64; 4] {
        unsafe { std::mem::transmute::<[__m128d; 2], [f64; 4]>(a.0) }
    }
    pub fn splat(x: f64) -> Lanes {
        let v = unsafe { _mm_set1_pd(x) };
        Lanes([v, v])
    }
    macro_rules! lanewise {
        ($name:ident, $intrinsic:ident, $out:ident) => {
            #[inline(always)]
            pub fn $name(a: Lanes, b: Lanes) -> $out {
                unsafe { $out([$intrinsic(a.0[0], b.0[0]), $intrinsic(a.0[1], b.0[1])]) }
            }
        };
    }
    lanewise!(add, _mm_add_pd, Lanes);
    lanewise!(sub, _mm_sub_pd, Lanes);
    lanewise!(mul, _mm_mul_pd, Lanes);
    lanewise!(div, _mm_div_pd, Lanes);
    lanewise!(gt, _mm_cmpgt_pd, Mask);
    lanewise!(lt, _mm_cmplt_pd, Mask);
    #[inline(always)]
    pub fn and(a: Mask, b: Mask) -> Mask {
        unsafe { Mask([_mm_and_pd(a.0[0], b.0[0]), _mm_and_pd(a.0[1], b.0[1])]) }
    }
    #[inline(always)]
    pub fn bitmask(a: Mask) -> u32 {
        unsafe { (_mm_movemask_pd(a.0[0]) | (_mm_movemask_pd(a.0[1]) << 2)) as u32 }
    }
}

#[cfg(not(all(target_arch = "x86_64", target_feature = "sse2")))]
mod imp {
    #[derive(Debug, Clone, Copy)]
    pub struct Lanes(pub [f64; 4]);
    #[derive(Debug, Clone, Copy)]
    pub struct Mask(pub [bool; 4]);

    pub fn from_array(a: [f64; 4]) -> Lanes {
        Lanes(a)
    }
    pub fn to_array(a: Lanes) -> [f64; 4] {
        a.0
    }
    pub fn splat(x: f64) -> Lanes {
        Lanes([x; 4])
    }
    macro_rules! lanewise {
        ($name:ident, $op:tt, $out:ident) => {
            #[inline(always)]
            pub fn $name(a: Lanes, b: Lanes) -> $out {
                $out(std::array::from_fn(|k| a.0[k] $op b.0[k]))
            }
        };
    }
    lanewise!(add, +, Lanes);
    lanewise!(sub, -, Lanes);
    lanewise!(mul, *, Lanes);
    lanewise!(div, /, Lanes);
    lanewise!(gt, >, Mask);
    lanewise!(lt, <, Mask);
    #[inline(always)]
    pub fn and(a: Mask, b: Mask) -> Mask {
        Mask(std::array::from_fn(|k| a.0[k] & b.0[k]))
    }
    #[inline(always)]
    pub fn bitmask(a: Mask) -> u32 {
        (0..4).fold(0, |m, k| m | ((a.0[k] as u32) << k))
    }
}

/// Four f64 values, one per lane.
#[derive(Debug, Clone, Copy)]
pub struct F64x4(imp::Lanes);

/// A yes or no per lane, from comparing two `F64x4` (false wherever either lane is NaN).
#[derive(Debug, Clone, Copy)]
pub struct Mask4(imp::Mask);

impl F64x4 {
    pub fn from_array(a: [f64; 4]) -> F64x4 {
        F64x4(imp::from_array(a))
    }
    pub fn to_array(self) -> [f64; 4] {
        imp::to_array(self.0)
    }
    #[inline(always)]
    pub fn splat(x: f64) -> F64x4 {
        F64x4(imp::splat(x))
    }
    #[inline(always)]
    pub fn gt(self, other: F64x4) -> Mask4 {
        Mask4(imp::gt(self.0, other.0))
    }
    #[inline(always)]
    pub fn lt(self, other: F64x4) -> Mask4 {
        Mask4(imp::lt(self.0, other.0))
    }
}

impl Mask4 {
    /// Bit `k` set for lane `k`.
    #[inline(always)]
    pub fn bits(self) -> u32 {
        imp::bitmask(self.0)
    }
}

impl BitAnd for Mask4 {
    type Output = Mask4;
    #[inline(always)]
    fn bitand(self, other: Mask4) -> Mask4 {
        Mask4(imp::and(self.0, other.0))
    }
}

macro_rules! arithmetic {
    ($trait:ident, $method:ident) => {
        impl $trait for F64x4 {
            type Output = F64x4;
            #[inline(always)]
            fn $method(self, other: F64x4) -> F64x4 {
                F64x4(imp::$method(self.0, other.0))
            }
        }
    };
}
arithmetic!(Add, add);
arithmetic!(Sub, sub);
arithmetic!(Mul, mul);
arithmetic!(Div, div);

#[cfg(test)]
mod tests {
    use super::*;

    /// Lane by lane as the scalar operations, to the bit, NaN and infinities included; lanes
    /// and mask bits in order.
    #[test]
    fn lanes_are_scalar_ieee_arithmetic() {
        let xs = [1.5, -0.0, f64::INFINITY, 3.0e-310];
        let ys = [0.1, 0.0, f64::INFINITY, -7.25];
        let (a, b) = (F64x4::from_array(xs), F64x4::from_array(ys));
        let bits = |v: [f64; 4]| v.map(f64::to_bits);
        assert_eq!(
            bits((a + b).to_array()),
            bits(std::array::from_fn(|k| xs[k] + ys[k]))
        );
        assert_eq!(
            bits((a - b).to_array()),
            bits(std::array::from_fn(|k| xs[k] - ys[k]))
        );
        assert_eq!(
            bits((a * b).to_array()),
            bits(std::array::from_fn(|k| xs[k] * ys[k]))
        );
        assert_eq!(
            bits((a / b).to_array()),
            bits(std::array::from_fn(|k| xs[k] / ys[k]))
        );
        let mask =
            |f: fn(f64, f64) -> bool| (0..4).fold(0, |m, k| m | ((f(xs[k], ys[k]) as u32) << k));
        assert_eq!(a.gt(b).bits(), mask(|x, y| x > y));
        assert_eq!(a.lt(b).bits(), mask(|x, y| x < y));
        assert_eq!((a.gt(b) & b.gt(a)).bits(), 0);
        assert_eq!((a.gt(b) & a.gt(b)).bits(), mask(|x, y| x > y));
        // inf - inf is NaN: every comparison false.
        let nan = a - b;
        assert_eq!((nan.gt(b).bits() | nan.lt(b).bits()) & 0b0100, 0);
        assert_eq!(F64x4::splat(2.0).to_array(), [2.0; 4]);
    }
}
