//! The executor's measured motion as the protocol's recorded recent motion, so a closed-loop run fills an
//! anchor's [`Anchor::recent_motion`](super::Anchor) (P_motion's reference) from what it executed.

use crate::executor::ExecutedMotion;
use crate::protocol::MotionSummary;

/// Distance, signed heading change (counter-clockwise positive, summed over the primitive steps and not
/// wrapped: [`MotionSummary`] wraps it on use) and collision count, widened to f64. The executor measures
/// them on its estimated pose, which is what the robot itself can recall.
impl From<&ExecutedMotion> for MotionSummary {
    fn from(m: &ExecutedMotion) -> Self {
        MotionSummary {
            distance_m: f64::from(m.distance_m),
            heading_change_rad: f64::from(m.heading_change_rad),
            collisions: m.collisions,
        }
    }
}

impl From<ExecutedMotion> for MotionSummary {
    fn from(m: ExecutedMotion) -> Self {
        MotionSummary::from(&m)
    }
}
