//! `exp` for the friction models, table-driven and inlined.
//!
//! A plant with Stribeck friction and a tanh sign evaluates `exp` twice per
//! joint per RK4 stage, 48 times per control tick of a 6-axis arm, and the C
//! library's (a call through the PLT and an errno wrapper) was 9 % of a tick.
//!
//! `x = (128 k + j) ln2 / 128 + r` with `|r| <= ln2 / 256`, by a two-part
//! Cody-Waite reduction (FreeBSD msun's split of `ln 2`, scaled by 1/128: the
//! high part has 32 significant bits, so `n ln2_hi / 128` is exact for the
//! `|n| < 2^21` of the fast range); then `e^x = 2^k 2^(j/128) e^r` with
//! `2^(j/128)` from a table (each entry the correctly rounded value, checked
//! against `libm::exp2` below) and `e^r = 1 + r + r^2 (1/2 + r/6 + r^2 (1/24 +
//! r/120))` (truncation below `5e-19` relative). Within 1 ulp of
//! `libm::exp` for `|x| <= 708` (checked below); `libm::exp` itself beyond
//! (overflow, underflow to subnormals, infinities, NaN).

/// `128 / ln 2`.
const N_INV_LN2: f64 = 128.0 * core::f64::consts::LOG2_E;
/// High part of `ln 2 / 128` (msun `ln2HI / 128`).
const LN2N_HI: f64 = f64::from_bits(0x3F762E42FEE00000);
/// `ln 2 / 128 - LN2N_HI` (msun `ln2LO / 128`).
const LN2N_LO: f64 = f64::from_bits(0x3D7A39EF35793C76);
/// `1.5 * 2^52`: adding it rounds to an integer held in the low mantissa bits.
const TO_INT: f64 = 6_755_399_441_055_744.0;
/// Largest `|x|` the fast path takes: `e^-708 = 3.3e-308` is still a normal
/// number and `e^708` finite.
const MAX_FAST: f64 = 708.0;

/// `2^(j/128)`, `j = 0..128`, as bits (generated with Python's correctly
/// rounded `2.0 ** (j / 128)`; the test below checks each against `libm`).
const EXP2_J128: [u64; 128] = [
    0x3FF0000000000000,
    0x3FF0163DA9FB3335,
    0x3FF02C9A3E778061,
    0x3FF04315E86E7F85,
    0x3FF059B0D3158574,
    0x3FF0706B29DDF6DE,
    0x3FF0874518759BC8,
    0x3FF09E3ECAC6F383,
    0x3FF0B5586CF9890F,
    0x3FF0CC922B7247F7,
    0x3FF0E3EC32D3D1A2,
    0x3FF0FB66AFFED31B,
    0x3FF11301D0125B51,
    0x3FF12ABDC06C31CC,
    0x3FF1429AAEA92DE0,
    0x3FF15A98C8A58E51,
    0x3FF172B83C7D517B,
    0x3FF18AF9388C8DEA,
    0x3FF1A35BEB6FCB75,
    0x3FF1BBE084045CD4,
    0x3FF1D4873168B9AA,
    0x3FF1ED5022FCD91D,
    0x3FF2063B88628CD6,
    0x3FF21F49917DDC96,
    0x3FF2387A6E756238,
    0x3FF251CE4FB2A63F,
    0x3FF26B4565E27CDD,
    0x3FF284DFE1F56381,
    0x3FF29E9DF51FDEE1,
    0x3FF2B87FD0DAD990,
    0x3FF2D285A6E4030B,
    0x3FF2ECAFA93E2F56,
    0x3FF306FE0A31B715,
    0x3FF32170FC4CD831,
    0x3FF33C08B26416FF,
    0x3FF356C55F929FF1,
    0x3FF371A7373AA9CB,
    0x3FF38CAE6D05D866,
    0x3FF3A7DB34E59FF7,
    0x3FF3C32DC313A8E5,
    0x3FF3DEA64C123422,
    0x3FF3FA4504AC801C,
    0x3FF4160A21F72E2A,
    0x3FF431F5D950A897,
    0x3FF44E086061892D,
    0x3FF46A41ED1D0057,
    0x3FF486A2B5C13CD0,
    0x3FF4A32AF0D7D3DE,
    0x3FF4BFDAD5362A27,
    0x3FF4DCB299FDDD0D,
    0x3FF4F9B2769D2CA7,
    0x3FF516DAA2CF6642,
    0x3FF5342B569D4F82,
    0x3FF551A4CA5D920F,
    0x3FF56F4736B527DA,
    0x3FF58D12D497C7FD,
    0x3FF5AB07DD485429,
    0x3FF5C9268A5946B7,
    0x3FF5E76F15AD2148,
    0x3FF605E1B976DC09,
    0x3FF6247EB03A5585,
    0x3FF6434634CCC320,
    0x3FF6623882552225,
    0x3FF68155D44CA973,
    0x3FF6A09E667F3BCD,
    0x3FF6C012750BDABF,
    0x3FF6DFB23C651A2F,
    0x3FF6FF7DF9519484,
    0x3FF71F75E8EC5F74,
    0x3FF73F9A48A58174,
    0x3FF75FEB564267C9,
    0x3FF780694FDE5D3F,
    0x3FF7A11473EB0187,
    0x3FF7C1ED0130C132,
    0x3FF7E2F336CF4E62,
    0x3FF80427543E1A12,
    0x3FF82589994CCE13,
    0x3FF8471A4623C7AD,
    0x3FF868D99B4492ED,
    0x3FF88AC7D98A6699,
    0x3FF8ACE5422AA0DB,
    0x3FF8CF3216B5448C,
    0x3FF8F1AE99157736,
    0x3FF9145B0B91FFC6,
    0x3FF93737B0CDC5E5,
    0x3FF95A44CBC8520F,
    0x3FF97D829FDE4E50,
    0x3FF9A0F170CA07BA,
    0x3FF9C49182A3F090,
    0x3FF9E86319E32323,
    0x3FFA0C667B5DE565,
    0x3FFA309BEC4A2D33,
    0x3FFA5503B23E255D,
    0x3FFA799E1330B358,
    0x3FFA9E6B5579FDBF,
    0x3FFAC36BBFD3F37A,
    0x3FFAE89F995AD3AD,
    0x3FFB0E07298DB666,
    0x3FFB33A2B84F15FB,
    0x3FFB59728DE5593A,
    0x3FFB7F76F2FB5E47,
    0x3FFBA5B030A1064A,
    0x3FFBCC1E904BC1D2,
    0x3FFBF2C25BD71E09,
    0x3FFC199BDD85529C,
    0x3FFC40AB5FFFD07A,
    0x3FFC67F12E57D14B,
    0x3FFC8F6D9406E7B5,
    0x3FFCB720DCEF9069,
    0x3FFCDF0B555DC3FA,
    0x3FFD072D4A07897C,
    0x3FFD2F87080D89F2,
    0x3FFD5818DCFBA487,
    0x3FFD80E316C98398,
    0x3FFDA9E603DB3285,
    0x3FFDD321F301B460,
    0x3FFDFC97337B9B5F,
    0x3FFE264614F5A129,
    0x3FFE502EE78B3FF6,
    0x3FFE7A51FBC74C83,
    0x3FFEA4AFA2A490DA,
    0x3FFECF482D8E67F1,
    0x3FFEFA1BEE615A27,
    0x3FFF252B376BBA97,
    0x3FFF50765B6E4540,
    0x3FFF7BFDAD9CBE14,
    0x3FFFA7C1819E90D8,
    0x3FFFD3C22B8F71F1,
];

/// `e^x`, within 1 ulp of `libm::exp` (see the module docs). NaN gives NaN.
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    if libm::fabs(x) <= MAX_FAST {
        exp_fast(x)
    } else {
        libm::exp(x)
    }
}

#[inline(always)]
fn exp_fast(x: f64) -> f64 {
    let t = x * N_INV_LN2 + TO_INT;
    let nf = t - TO_INT;
    // t = 1.5 2^52 + n with a unit last place: its bits minus those of
    // 1.5 2^52 are n in two's complement
    let n = (t.to_bits() as i64).wrapping_sub(TO_INT.to_bits() as i64);
    let r = (x - nf * LN2N_HI) - nf * LN2N_LO;
    let r2 = r * r;
    let p = r + r2 * ((0.5 + r * (1.0 / 6.0)) + r2 * (1.0 / 24.0 + r * (1.0 / 120.0)));
    // 2^(n >> 7) 2^(j/128): the table entry with n >> 7 added to its
    // exponent (|n >> 7| <= 1022 and the entry in [1, 2): a normal number)
    let j = (n & 127) as usize;
    let scale = f64::from_bits(EXP2_J128[j].wrapping_add(((n >> 7) as u64) << 52));
    scale + scale * p
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(got: f64, want: f64) -> f64 {
        let a = libm::fabs(want);
        let ulp = f64::from_bits(a.to_bits() + 1) - a;
        libm::fabs(got - want) / ulp
    }

    #[test]
    fn table_is_exp2() {
        for (j, &b) in EXP2_J128.iter().enumerate() {
            assert_eq!(f64::from_bits(b), libm::exp2(j as f64 / 128.0), "j = {j}");
        }
        assert_eq!(LN2N_HI * 128.0 + LN2N_LO * 128.0, core::f64::consts::LN_2);
        // 21 trailing zero bits: n LN2N_HI is exact for |n| < 2^21
        assert_eq!(LN2N_HI.to_bits() & 0x1F_FFFF, 0);
    }

    /// Within 1 ulp of `libm::exp` (itself within 1 ulp of the truth: two
    /// roundings of up to half an ulp each can add up to one) on a dense
    /// sample of the fast range, small arguments, and the reduction's edges.
    #[test]
    fn agrees_with_libm() {
        let mut worst = (0.0f64, 0.0f64);
        let mut check = |x: f64| {
            let e = ulps(exp(x), libm::exp(x));
            if e > worst.0 {
                worst = (e, x);
            }
        };
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        for _ in 0..1_000_000 {
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            let u = state.wrapping_mul(0x2545_F491_4F6C_DD1D);
            let v = (u >> 11) as f64 / (1u64 << 53) as f64;
            check((2.0 * v - 1.0) * MAX_FAST);
            // the friction models' range, densely
            check(-44.0 * v);
            let small = libm::exp2(-40.0 + 45.0 * v);
            check(if u & 1 == 0 { small } else { -small });
        }
        let step = core::f64::consts::LN_2 / 128.0;
        for n in -130_000..130_000 {
            let x = (n as f64 + 0.5) * step;
            if libm::fabs(x) <= MAX_FAST {
                check(x);
                check(f64::from_bits(x.to_bits() + 1));
            }
        }
        for x in [0.0, -0.0, 1e-300, -1e-300, MAX_FAST, -MAX_FAST, 1.0, -1.0] {
            check(x);
        }
        println!("worst: {} ulp at x = {:e}", worst.0, worst.1);
        assert!(worst.0 <= 1.0, "{} ulp at x = {:e}", worst.0, worst.1);
    }

    #[test]
    fn exact_values_and_fallback() {
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(-0.0), 1.0);
        for x in [
            MAX_FAST * 1.000_001,
            709.7,
            710.0,
            -709.0,
            -745.0,
            -746.0,
            1e300,
        ] {
            assert_eq!(exp(x).to_bits(), libm::exp(x).to_bits(), "x = {x}");
        }
        assert!(exp(f64::NAN).is_nan());
        assert_eq!(exp(f64::NEG_INFINITY), 0.0);
        assert_eq!(exp(f64::INFINITY), f64::INFINITY);
    }
}
