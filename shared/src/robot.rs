//! The robot that performs the steps (the paper's §Robot Manipulability): how
//! hard it presses and how much room its gripper and support tool need. The
//! build state carries it; the `robot` mask (U, `mask::robot`) checks steps
//! against it.

use serde::{Deserialize, Serialize};

/// From which side the gripper holds and presses the brick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "lowercase")]
pub enum Grasp {
    /// From above: the press pushes down.
    Top,
    /// From below: the press pushes up.
    Bottom,
}

impl Grasp {
    /// `"top"` or `"bottom"`.
    pub fn name(self) -> &'static str {
        match self {
            Grasp::Top => "top",
            Grasp::Bottom => "bottom",
        }
    }
}

/// A box around a brick: margins in studs along the brick's long and short
/// sides, and a height in layers on one side of it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Volume {
    /// Studs added on each end of the brick's long side.
    pub margin_long: u32,
    /// Studs added on each side of its short side.
    pub margin_short: u32,
    /// Layers it reaches beyond the brick.
    pub height: u32,
}

/// The robot: how hard it presses and how much room its tools need.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(default, deny_unknown_fields)]
pub struct RobotModel {
    /// Press weight, kg (the paper: 1 kg).
    pub press_kg: f64,
    /// Grasp sides to try, in order of preference.
    pub grasps: Vec<Grasp>,
    /// The gripper's volume `V_R` on the grasp side (its first layer is `a′`).
    pub gripper: Volume,
    /// The support tool's volume behind `a*`.
    pub support: Volume,
    /// Support positions tried per step (nearest first).
    pub max_support_candidates: usize,
}

impl Default for RobotModel {
    fn default() -> Self {
        RobotModel {
            press_kg: 1.0,
            grasps: vec![Grasp::Top, Grasp::Bottom],
            gripper: Volume {
                margin_long: 0,
                margin_short: 0,
                height: 2,
            },
            support: Volume {
                margin_long: 0,
                margin_short: 0,
                height: 1,
            },
            max_support_candidates: 8,
        }
    }
}

impl RobotModel {
    /// Heaviest press, kg.
    pub const PRESS_KG_MAX: f64 = 100.0;
    /// Largest margin or height of a tool's volume, studs or layers.
    pub const VOLUME_MAX: u32 = 16;
    /// Most support positions tried per step.
    pub const SUPPORT_CANDIDATES_MAX: usize = 10_000;

    /// Checks the model's values; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.press_kg.is_finite()
            && self.press_kg >= 0.0
            && self.press_kg <= Self::PRESS_KG_MAX)
        {
            return Err(format!(
                "press_kg: expected a weight in 0..={} kg",
                Self::PRESS_KG_MAX
            ));
        }
        if self.grasps.is_empty() {
            return Err("grasps: expected at least one of \"top\", \"bottom\"".into());
        }
        if self.gripper.height == 0 || self.support.height == 0 {
            return Err("gripper.height, support.height: expected at least 1 layer".into());
        }
        let m = Self::VOLUME_MAX;
        if self.gripper.height > m
            || self.support.height > m
            || self.gripper.margin_long.max(self.gripper.margin_short) > m
            || self.support.margin_long.max(self.support.margin_short) > m
        {
            return Err(format!(
                "gripper, support: margins and heights must be at most {m}"
            ));
        }
        if self.max_support_candidates > Self::SUPPORT_CANDIDATES_MAX {
            return Err(format!(
                "max_support_candidates: expected at most {}",
                Self::SUPPORT_CANDIDATES_MAX
            ));
        }
        Ok(())
    }
}
