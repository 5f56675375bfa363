//! The `tonemap` op: a preset name, a curve family and any parameter overridden next to it.

use serde::{Deserialize, Serialize};

use super::hable::{roots, HableCurve, HableParams, HABLE_PRESETS};
use super::piecewise::{PiecewiseCurve, PiecewiseParams, PIECEWISE_PRESETS};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CurveFamily {
    Hable,
    HablePiecewise,
}

/// `{"op": "tonemap", "curve": "hable", "preset": "uncharted2-blog", "white_point": 9.0}`.
/// Fields left out come from the preset; without a preset every parameter of the curve is needed.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TonemapSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curve: Option<CurveFamily>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shoulder_strength: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub linear_strength: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub linear_angle: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub toe_strength: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub toe_numerator: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub toe_denominator: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub white_point: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exposure_bias: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub toe_length: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shoulder_length: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shoulder_angle: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gamma: Option<f64>,
}

/// Every preset name with its family, for `lut bake --preset` and the web UI.
pub fn preset_names() -> Vec<(&'static str, CurveFamily)> {
    HABLE_PRESETS
        .iter()
        .map(|(n, _)| (*n, CurveFamily::Hable))
        .chain(
            PIECEWISE_PRESETS
                .iter()
                .map(|(n, _)| (*n, CurveFamily::HablePiecewise)),
        )
        .collect()
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Tonemap {
    Hable(HableCurve),
    Piecewise(PiecewiseCurve),
}

type FieldError = (String, String);

impl TonemapSpec {
    pub fn preset(name: &str) -> Self {
        TonemapSpec {
            preset: Some(name.to_string()),
            ..Default::default()
        }
    }

    /// The curve these fields describe, or the field that is wrong.
    pub fn resolve(&self) -> Result<Tonemap, FieldError> {
        let preset_family = match &self.preset {
            None => None,
            Some(name) => match preset_names().into_iter().find(|(n, _)| n == name) {
                Some((_, family)) => Some(family),
                None => {
                    let known: Vec<_> = preset_names().into_iter().map(|(n, _)| n).collect();
                    return Err((
                        "preset".into(),
                        format!("unknown preset `{name}`; known: {}", known.join(", ")),
                    ));
                }
            },
        };
        let family = match (self.curve, preset_family) {
            (Some(c), Some(p)) if c != p => {
                return Err((
                    "preset".into(),
                    format!(
                        "preset `{}` is a {p:?} curve, not {c:?}",
                        self.preset.as_deref().unwrap_or_default()
                    ),
                ));
            }
            (Some(c), _) => c,
            (None, Some(p)) => p,
            (None, None) => CurveFamily::Hable,
        };
        match family {
            CurveFamily::Hable => self
                .resolve_hable()
                .map(|p| Tonemap::Hable(HableCurve::new(p))),
            CurveFamily::HablePiecewise => {
                let params = self.resolve_piecewise()?;
                PiecewiseCurve::new(params)
                    .map(Tonemap::Piecewise)
                    .map_err(|(f, m)| (f.to_string(), m))
            }
        }
    }

    fn foreign(fields: &[(&str, Option<f64>)], family: &str) -> Result<(), FieldError> {
        match fields.iter().find(|(_, v)| v.is_some()) {
            Some((name, _)) => Err((
                name.to_string(),
                format!("is not a parameter of the {family} curve"),
            )),
            None => Ok(()),
        }
    }

    fn resolve_hable(&self) -> Result<HableParams, FieldError> {
        Self::foreign(
            &[
                ("toe_length", self.toe_length),
                ("shoulder_length", self.shoulder_length),
                ("shoulder_angle", self.shoulder_angle),
                ("gamma", self.gamma),
            ],
            "hable",
        )?;
        let base = self.preset.as_ref().and_then(|name| {
            HABLE_PRESETS
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, p)| *p)
        });
        let pick = |name: &str, value: Option<f64>, from_preset: Option<f64>| {
            value
                .or(from_preset)
                .ok_or_else(|| (name.to_string(), "is required without a preset".to_string()))
        };
        // One `pick` per field, each naming its field for the error: a loop over the fields
        // would need them as an array and lose the struct's names.
        Ok(HableParams {
            shoulder_strength: pick(
                "shoulder_strength",
                self.shoulder_strength,
                base.map(|b| b.shoulder_strength),
            )?,
            linear_strength: pick(
                "linear_strength",
                self.linear_strength,
                base.map(|b| b.linear_strength),
            )?,
            linear_angle: pick(
                "linear_angle",
                self.linear_angle,
                base.map(|b| b.linear_angle),
            )?,
            toe_strength: pick(
                "toe_strength",
                self.toe_strength,
                base.map(|b| b.toe_strength),
            )?,
            toe_numerator: pick(
                "toe_numerator",
                self.toe_numerator,
                base.map(|b| b.toe_numerator),
            )?,
            toe_denominator: pick(
                "toe_denominator",
                self.toe_denominator,
                base.map(|b| b.toe_denominator),
            )?,
            white_point: pick("white_point", self.white_point, base.map(|b| b.white_point))?,
            exposure_bias: self
                .exposure_bias
                .or(base.map(|b| b.exposure_bias))
                .unwrap_or(0.0),
        })
    }

    fn resolve_piecewise(&self) -> Result<PiecewiseParams, FieldError> {
        Self::foreign(
            &[
                ("linear_strength", self.linear_strength),
                ("linear_angle", self.linear_angle),
                ("toe_numerator", self.toe_numerator),
                ("toe_denominator", self.toe_denominator),
                ("white_point", self.white_point),
            ],
            "hable-piecewise",
        )?;
        let base = self
            .preset
            .as_ref()
            .and_then(|name| {
                PIECEWISE_PRESETS
                    .iter()
                    .find(|(n, _)| n == name)
                    .map(|(_, p)| *p)
            })
            .unwrap_or(PIECEWISE_PRESETS[0].1);
        Ok(PiecewiseParams {
            toe_strength: self.toe_strength.unwrap_or(base.toe_strength),
            toe_length: self.toe_length.unwrap_or(base.toe_length),
            shoulder_strength: self.shoulder_strength.unwrap_or(base.shoulder_strength),
            shoulder_length: self.shoulder_length.unwrap_or(base.shoulder_length),
            shoulder_angle: self.shoulder_angle.unwrap_or(base.shoulder_angle),
            gamma: self.gamma.unwrap_or(base.gamma),
            exposure_bias: self.exposure_bias.unwrap_or(base.exposure_bias),
        })
    }
}

impl Tonemap {
    pub fn eval(&self, x: f64) -> f64 {
        match self {
            Tonemap::Hable(c) => c.eval(x),
            Tonemap::Piecewise(c) => c.eval(x),
        }
    }

    /// Validates over scene-linear inputs `[0, x_max]`; warnings for a non-monotonic Hable curve.
    pub fn check(&self, x_max: f64) -> Result<Vec<String>, FieldError> {
        match self {
            Tonemap::Hable(c) => c.check(x_max).map_err(|(f, m)| (f.to_string(), m)),
            // Validated when built; its segments are increasing by construction.
            Tonemap::Piecewise(_) => Ok(Vec::new()),
        }
    }

    /// The smallest and largest output on `[lo, hi]`, including turning points inside.
    pub fn range_on(&self, lo: f64, hi: f64) -> (f64, f64) {
        let mut xs = vec![lo, hi];
        if let Tonemap::Hable(c) = self {
            let s = c.params().exposure_bias.exp2();
            xs.extend(
                c.turning_points()
                    .into_iter()
                    .map(|x| x / s)
                    .filter(|x| *x > lo && *x < hi),
            );
        }
        let ys: Vec<f64> = xs.iter().map(|x| self.eval(*x)).collect();
        (
            ys.iter().copied().fold(f64::INFINITY, f64::min),
            ys.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    }
}

impl HableCurve {
    /// Curve inputs (after the bias) where the slope is zero.
    pub fn turning_points(&self) -> Vec<f64> {
        let (c2, c1, c0) = self.slope_quadratic();
        roots(c2, c1, c0).into_iter().filter(|x| *x > 0.0).collect()
    }
}
