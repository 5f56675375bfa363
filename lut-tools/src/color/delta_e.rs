//! Colour differences between display-referred sRGB code values: CIEDE2000 (CIE 142-2001, with
//! the formulation of Sharma, Wu & Dalal 2005) and ΔE ITP (ITU-R BT.2124).
//!
//! Conventions, pinned so the reference checks can reproduce them with colour-science:
//! - sRGB codes are decoded with the IEC 61966-2-1 curve to linear BT.709 / D65.
//! - Lab uses the CIE 1931 2° D65 white (x 0.3127, y 0.3290) with Y = 1 for code value 1.
//! - ICtCp takes linear BT.2020 where code value 1 is 100 cd/m² (SDR reference white), through
//!   BT.2100 PQ.

use glam::{DMat3, DVec3};

use super::srgb;

const D65_XY: (f64, f64) = (0.3127, 0.3290);
const BT709_PRIMARIES: [(f64, f64); 3] = [(0.64, 0.33), (0.30, 0.60), (0.15, 0.06)];
const BT2020_PRIMARIES: [(f64, f64); 3] = [(0.708, 0.292), (0.170, 0.797), (0.131, 0.046)];
/// Luminance of code value 1 for ΔE ITP.
pub const ITP_REFERENCE_WHITE_NITS: f64 = 100.0;

fn xy_to_xyz((x, y): (f64, f64)) -> DVec3 {
    DVec3::new(x / y, 1.0, (1.0 - x - y) / y)
}

/// The normalised primary matrix (RGB → XYZ) of a set of primaries and a white (SMPTE RP 177).
pub fn rgb_to_xyz_matrix(primaries: [(f64, f64); 3], white: (f64, f64)) -> DMat3 {
    let columns = DMat3::from_cols(
        xy_to_xyz(primaries[0]),
        xy_to_xyz(primaries[1]),
        xy_to_xyz(primaries[2]),
    );
    let scale = columns.inverse() * xy_to_xyz(white);
    DMat3::from_cols(
        columns.x_axis * scale.x,
        columns.y_axis * scale.y,
        columns.z_axis * scale.z,
    )
}

pub fn bt709_to_xyz() -> DMat3 {
    rgb_to_xyz_matrix(BT709_PRIMARIES, D65_XY)
}

pub fn bt709_to_bt2020() -> DMat3 {
    rgb_to_xyz_matrix(BT2020_PRIMARIES, D65_XY).inverse() * bt709_to_xyz()
}

/// Precomputed matrices so that checking a million samples does not rebuild them.
#[derive(Debug, Clone, Copy)]
pub struct DeltaE {
    to_xyz: DMat3,
    white: DVec3,
    to_2020: DMat3,
}

impl Default for DeltaE {
    fn default() -> Self {
        Self {
            to_xyz: bt709_to_xyz(),
            white: xy_to_xyz(D65_XY),
            to_2020: bt709_to_bt2020(),
        }
    }
}

impl DeltaE {
    pub fn lab(&self, code: [f64; 3]) -> DVec3 {
        let linear = DVec3::from_array(code.map(srgb::decode));
        let xyz = (self.to_xyz * linear) / self.white;
        let f = xyz.to_array().map(lab_f);
        DVec3::new(
            116.0 * f[1] - 16.0,
            500.0 * (f[0] - f[1]),
            200.0 * (f[1] - f[2]),
        )
    }

    pub fn ictcp(&self, code: [f64; 3]) -> DVec3 {
        let linear = DVec3::from_array(code.map(srgb::decode));
        let rgb2020 = self.to_2020 * linear;
        let lms = DMat3::from_cols_array(&[
            1688.0, 683.0, 99.0, 2146.0, 2951.0, 309.0, 262.0, 462.0, 3688.0,
        ]) / 4096.0
            * rgb2020;
        let pq = (lms * (ITP_REFERENCE_WHITE_NITS / 10_000.0))
            .to_array()
            .map(pq_inverse_eotf);
        let to_ictcp = DMat3::from_cols_array(&[
            2048.0, 6610.0, 17933.0, 2048.0, -13613.0, -17390.0, 0.0, 7003.0, -543.0,
        ]) / 4096.0;
        to_ictcp * DVec3::from_array(pq)
    }

    pub fn ciede2000(&self, a: [f64; 3], b: [f64; 3]) -> f64 {
        ciede2000(self.lab(a), self.lab(b))
    }

    /// ΔE ITP = 720 · sqrt(ΔI² + (ΔT)² + ΔP²) with T = Ct/2, P = Cp (BT.2124).
    pub fn itp(&self, a: [f64; 3], b: [f64; 3]) -> f64 {
        let d = self.ictcp(a) - self.ictcp(b);
        720.0 * (d.x * d.x + 0.25 * d.y * d.y + d.z * d.z).sqrt()
    }
}

fn lab_f(t: f64) -> f64 {
    const EPSILON: f64 = 216.0 / 24389.0;
    const KAPPA: f64 = 24389.0 / 27.0;
    if t > EPSILON {
        t.cbrt()
    } else {
        (KAPPA * t + 16.0) / 116.0
    }
}

/// SMPTE ST 2084 inverse EOTF; `y` is luminance / 10000 cd/m². Negative light is clamped to 0.
fn pq_inverse_eotf(y: f64) -> f64 {
    const M1: f64 = 2610.0 / 16384.0;
    const M2: f64 = 2523.0 / 4096.0 * 128.0;
    const C1: f64 = 3424.0 / 4096.0;
    const C2: f64 = 2413.0 / 4096.0 * 32.0;
    const C3: f64 = 2392.0 / 4096.0 * 32.0;
    let ym = y.max(0.0).powf(M1);
    ((C1 + C2 * ym) / (1.0 + C3 * ym)).powf(M2)
}

/// CIEDE2000 between two Lab colours, kL = kC = kH = 1.
pub fn ciede2000(lab1: DVec3, lab2: DVec3) -> f64 {
    use std::f64::consts::PI;
    let (l1, a1, b1) = (lab1.x, lab1.y, lab1.z);
    let (l2, a2, b2) = (lab2.x, lab2.y, lab2.z);
    let c_bar = 0.5 * (a1.hypot(b1) + a2.hypot(b2));
    let c7 = c_bar.powi(7);
    let g = 0.5 * (1.0 - (c7 / (c7 + 25f64.powi(7))).sqrt());
    let a1p = (1.0 + g) * a1;
    let a2p = (1.0 + g) * a2;
    let c1p = a1p.hypot(b1);
    let c2p = a2p.hypot(b2);
    let hue = |b: f64, a: f64| {
        if b == 0.0 && a == 0.0 {
            0.0
        } else {
            let h = b.atan2(a).to_degrees();
            if h < 0.0 {
                h + 360.0
            } else {
                h
            }
        }
    };
    let h1p = hue(b1, a1p);
    let h2p = hue(b2, a2p);

    let dl = l2 - l1;
    let dc = c2p - c1p;
    let dh = if c1p * c2p == 0.0 {
        0.0
    } else if (h2p - h1p).abs() <= 180.0 {
        h2p - h1p
    } else if h2p - h1p > 180.0 {
        h2p - h1p - 360.0
    } else {
        h2p - h1p + 360.0
    };
    let d_big_h = 2.0 * (c1p * c2p).sqrt() * (dh.to_radians() / 2.0).sin();

    let l_bar = 0.5 * (l1 + l2);
    let c_bar_p = 0.5 * (c1p + c2p);
    let h_bar = if c1p * c2p == 0.0 {
        h1p + h2p
    } else if (h1p - h2p).abs() <= 180.0 {
        0.5 * (h1p + h2p)
    } else if h1p + h2p < 360.0 {
        0.5 * (h1p + h2p + 360.0)
    } else {
        0.5 * (h1p + h2p - 360.0)
    };
    let t = 1.0 - 0.17 * (h_bar - 30.0).to_radians().cos()
        + 0.24 * (2.0 * h_bar).to_radians().cos()
        + 0.32 * (3.0 * h_bar + 6.0).to_radians().cos()
        - 0.20 * (4.0 * h_bar - 63.0).to_radians().cos();
    let d_theta = 30.0 * (-((h_bar - 275.0) / 25.0).powi(2)).exp();
    let c7p = c_bar_p.powi(7);
    let r_c = 2.0 * (c7p / (c7p + 25f64.powi(7))).sqrt();
    let l50 = (l_bar - 50.0).powi(2);
    let s_l = 1.0 + 0.015 * l50 / (20.0 + l50).sqrt();
    let s_c = 1.0 + 0.045 * c_bar_p;
    let s_h = 1.0 + 0.015 * c_bar_p * t;
    let r_t = -(2.0 * d_theta * PI / 180.0).sin() * r_c;
    let tl = dl / s_l;
    let tc = dc / s_c;
    let th = d_big_h / s_h;
    (tl * tl + tc * tc + th * th + r_t * tc * th).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pairs 1, 7 and 17 of Sharma, Wu & Dalal (2005), Table 1.
    #[test]
    fn ciede2000_matches_sharma_reference_pairs() {
        let cases = [
            ([50.0, 2.6772, -79.7751], [50.0, 0.0, -82.7485], 2.0425),
            ([50.0, 0.0, 0.0], [50.0, -1.0, 2.0], 2.3669),
            ([50.0, 2.5, 0.0], [73.0, 25.0, -18.0], 27.1492),
        ];
        for (a, b, expected) in cases {
            let got = ciede2000(DVec3::from_array(a), DVec3::from_array(b));
            assert!(
                (got - expected).abs() < 1e-4,
                "{a:?} {b:?}: {got} != {expected}"
            );
        }
    }

    #[test]
    fn srgb_matrix_matches_iec_values() {
        let m = bt709_to_xyz();
        assert!((m.x_axis.x - 0.4124).abs() < 1e-4);
        assert!((m.y_axis.y - 0.7152).abs() < 1e-4);
        assert!((m.z_axis.z - 0.9505).abs() < 1e-4);
    }

    #[test]
    fn white_is_l100_and_neutral() {
        let de = DeltaE::default();
        let lab = de.lab([1.0, 1.0, 1.0]);
        assert!((lab.x - 100.0).abs() < 1e-9 && lab.y.abs() < 1e-9 && lab.z.abs() < 1e-9);
        assert_eq!(de.itp([0.3, 0.5, 0.7], [0.3, 0.5, 0.7]), 0.0);
        assert!(de.itp([0.5; 3], [0.51; 3]) > 0.5);
    }
}
