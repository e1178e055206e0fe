//! Named critics (as Nav2's MPPI calls its cost terms): every cost term of the candidate
//! sampler and every stage cost of MPPI, each with its name, its weight and an enable switch.
//!
//! The weights stay where the configuration has always had them (`sample.w_occ`,
//! `mppi.w_enc`, ...); the switches are the tables `sample.critics` and `mppi.critics`
//! (every switch on by default), and the map keep-out's switch is `mppi.map_keepout`.
//! A disabled critic weighs zero: the fused kernels evaluate the critics exactly as before,
//! with the enabled weights, so with every critic on the planner's output is bit-identical
//! to a planner without switches.

use crate::config::{MppiConfig, SampleConfig};
use serde::{Deserialize, Serialize};

/// A cost term of the candidate sampler (paper Eq. 4: its five terms, in this order).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SampleCritic {
    /// Occlusion of the target by the pedestrians (Eq. 5), weight `sample.w_occ`.
    Occlusion,
    /// Proximity to the nearest predicted pedestrian (Eq. 6), weight `sample.w_prox`.
    Proximity,
    /// Deviation from the desired following distance (Eq. 8), weight `sample.w_dist`.
    Distance,
    /// Travel from the robot (Eq. 9), weight `sample.w_trav`.
    Travel,
    /// Distance to the previous following point (Eq. 10), weight `sample.w_stick`.
    Stickiness,
}

impl SampleCritic {
    /// Number of sampler critics.
    pub const COUNT: usize = 5;
    /// Every sampler critic, in the order of [`crate::sample::Candidate::terms`].
    pub const ALL: [SampleCritic; Self::COUNT] = [
        Self::Occlusion,
        Self::Proximity,
        Self::Distance,
        Self::Travel,
        Self::Stickiness,
    ];

    /// Position in [`Self::ALL`] (and in every per-critic array of the sampler).
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Name, as in the configuration's `sample.critics` table and in telemetry.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Occlusion => "occlusion",
            Self::Proximity => "proximity",
            Self::Distance => "distance",
            Self::Travel => "travel",
            Self::Stickiness => "stickiness",
        }
    }

    /// The configured weight (whether or not the critic is enabled).
    pub fn weight(self, s: &SampleConfig) -> f32 {
        match self {
            Self::Occlusion => s.w_occ,
            Self::Proximity => s.w_prox,
            Self::Distance => s.w_dist,
            Self::Travel => s.w_trav,
            Self::Stickiness => s.w_stick,
        }
    }

    /// Its switch in `sample.critics`.
    pub fn enabled(self, s: &SampleConfig) -> bool {
        let c = &s.critics;
        match self {
            Self::Occlusion => c.occlusion,
            Self::Proximity => c.proximity,
            Self::Distance => c.distance,
            Self::Travel => c.travel,
            Self::Stickiness => c.stickiness,
        }
    }

    /// The weight the sampler uses: the configured one when enabled, else zero.
    pub fn effective_weight(self, s: &SampleConfig) -> f32 {
        if self.enabled(s) {
            self.weight(s)
        } else {
            0.0
        }
    }

    /// The effective weights of every sampler critic, in [`Self::ALL`]'s order.
    pub fn weights(s: &SampleConfig) -> [f32; Self::COUNT] {
        Self::ALL.map(|c| c.effective_weight(s))
    }
}

/// A stage cost of prediction-aware MPPI (paper Eq. 12 and 14, and the terms added to it
/// here). The MPPI control-cost term γ·uᵀΣ⁻¹ε is part of the sampling method, not a critic:
/// it is always on, weighted by `mppi.gamma`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MppiCritic {
    /// Goal tracking |p_k − g_k|² (Eq. 12), weight `mppi.w_goal`.
    Goal,
    /// Encroachment of the pedestrians' safety zones (Eq. 14), radius `mppi.d_safe` (grown
    /// while unseen), weight `mppi.w_enc`.
    Encroachment,
    /// The target's own keep-clear zone (same form), radius `mppi.target_clearance`,
    /// weight `mppi.w_target`.
    TargetClearance,
    /// The steep collision keep-out around everyone, target included (same form), radius
    /// `mppi.collision_radius`, weight `mppi.w_collision`.
    Collision,
    /// Control effort v² + ω² (Eq. 12), weight `mppi.w_u`.
    Effort,
    /// The local map's keep-out (same form, per occupied cell, see [`crate::mppi::map`]),
    /// clearance `mppi.map_clearance`, weight `mppi.w_map`; its switch is `mppi.map_keepout`.
    Map,
    /// The line of sight to the target: pedestrians predicted between the robot and the
    /// target, nearer the sight line than `mppi.sight_radius` (0 = off, the default),
    /// weight `mppi.w_sight` ([`crate::mppi::model::sight_cost`]; not in the paper).
    Sight,
}

impl MppiCritic {
    /// Number of MPPI critics.
    pub const COUNT: usize = 7;
    /// Every MPPI critic, in the order of every per-critic array of MPPI.
    pub const ALL: [MppiCritic; Self::COUNT] = [
        Self::Goal,
        Self::Encroachment,
        Self::TargetClearance,
        Self::Collision,
        Self::Effort,
        Self::Map,
        Self::Sight,
    ];

    /// Position in [`Self::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Name, as in the configuration's `mppi.critics` table and in telemetry.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Goal => "goal",
            Self::Encroachment => "encroachment",
            Self::TargetClearance => "target_clearance",
            Self::Collision => "collision",
            Self::Effort => "effort",
            Self::Map => "map",
            Self::Sight => "sight",
        }
    }

    /// The configured weight (whether or not the critic is enabled).
    pub fn weight(self, m: &MppiConfig) -> f32 {
        match self {
            Self::Goal => m.w_goal,
            Self::Encroachment => m.w_enc,
            Self::TargetClearance => m.w_target,
            Self::Collision => m.w_collision,
            Self::Effort => m.w_u,
            Self::Map => m.w_map,
            Self::Sight => m.w_sight,
        }
    }

    /// Its switch: in `mppi.critics`, `mppi.map_keepout` for the map.
    pub fn enabled(self, m: &MppiConfig) -> bool {
        let c = &m.critics;
        match self {
            Self::Goal => c.goal,
            Self::Encroachment => c.encroachment,
            Self::TargetClearance => c.target_clearance,
            Self::Collision => c.collision,
            Self::Effort => c.effort,
            Self::Map => m.map_keepout,
            Self::Sight => c.sight,
        }
    }

    /// The weight the rollouts use: the configured one when enabled, else zero.
    pub fn effective_weight(self, m: &MppiConfig) -> f32 {
        if self.enabled(m) {
            self.weight(m)
        } else {
            0.0
        }
    }
}

/// The enable switches of the sampler's critics (`sample.critics`; all on by default).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SampleCritics {
    /// [`SampleCritic::Occlusion`].
    pub occlusion: bool,
    /// [`SampleCritic::Proximity`].
    pub proximity: bool,
    /// [`SampleCritic::Distance`].
    pub distance: bool,
    /// [`SampleCritic::Travel`].
    pub travel: bool,
    /// [`SampleCritic::Stickiness`].
    pub stickiness: bool,
}

impl SampleCritics {
    /// Every critic on (the default).
    pub const ALL_ON: Self = Self {
        occlusion: true,
        proximity: true,
        distance: true,
        travel: true,
        stickiness: true,
    };
}

impl Default for SampleCritics {
    fn default() -> Self {
        Self::ALL_ON
    }
}

/// The enable switches of MPPI's critics (`mppi.critics`; all on by default). The map
/// keep-out's switch is `mppi.map_keepout`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MppiCritics {
    /// [`MppiCritic::Goal`].
    pub goal: bool,
    /// [`MppiCritic::Encroachment`].
    pub encroachment: bool,
    /// [`MppiCritic::TargetClearance`].
    pub target_clearance: bool,
    /// [`MppiCritic::Collision`].
    pub collision: bool,
    /// [`MppiCritic::Effort`].
    pub effort: bool,
    /// [`MppiCritic::Sight`] (on, but its radius `mppi.sight_radius` is 0 by default).
    pub sight: bool,
}

impl MppiCritics {
    /// Every critic on (the default).
    pub const ALL_ON: Self = Self {
        goal: true,
        encroachment: true,
        target_clearance: true,
        collision: true,
        effort: true,
        sight: true,
    };
}

impl Default for MppiCritics {
    fn default() -> Self {
        Self::ALL_ON
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::PlannerConfig;

    #[test]
    fn names_indices_and_default_weights() {
        for (i, c) in SampleCritic::ALL.iter().enumerate() {
            assert_eq!(c.index(), i);
        }
        for (i, c) in MppiCritic::ALL.iter().enumerate() {
            assert_eq!(c.index(), i);
        }
        assert_eq!(
            SampleCritic::ALL.map(SampleCritic::name),
            ["occlusion", "proximity", "distance", "travel", "stickiness"]
        );
        let cfg = PlannerConfig::default();
        let s = &cfg.sample;
        assert_eq!(
            SampleCritic::weights(s),
            [s.w_occ, s.w_prox, s.w_dist, s.w_trav, s.w_stick]
        );
        for c in MppiCritic::ALL {
            assert!(c.enabled(&cfg.mppi), "{}", c.name());
            assert_eq!(c.effective_weight(&cfg.mppi), c.weight(&cfg.mppi));
        }
    }

    #[test]
    fn a_disabled_critic_weighs_zero_and_only_it() {
        let mut cfg = PlannerConfig::default();
        cfg.sample.critics.travel = false;
        let w = SampleCritic::weights(&cfg.sample);
        assert_eq!(w[SampleCritic::Travel.index()], 0.0);
        assert_eq!(w[SampleCritic::Distance.index()], cfg.sample.w_dist);
        cfg.mppi.critics.collision = false;
        cfg.mppi.map_keepout = false;
        assert_eq!(MppiCritic::Collision.effective_weight(&cfg.mppi), 0.0);
        assert_eq!(MppiCritic::Map.effective_weight(&cfg.mppi), 0.0);
        assert_eq!(MppiCritic::Goal.effective_weight(&cfg.mppi), 1.0);
    }
}
