//! [`ObservationPool`]: stitched frames handed back after an episode's export and rendered into again.
//!
//! A data build renders about 22 full frames per episode (2.2 MB each with the default rig), keeps them
//! for the export, then drops them. Allocating every frame zeroed cost a memset per buffer (1.2% of a
//! build's CPU time in `perf`) and the kernel's page faults on fresh pages (the build's system time halved
//! without them). A render writes every pixel of all three buffers (the panels tile the stitched width and
//! the resolve covers each row), so a recycled frame needs no clearing and renders to the same bits as a
//! new one. The pool holds at most [`ObservationPool::CAPACITY`] frames, about 140 MB with the default
//! rig.

use std::sync::Mutex;

use gvln_sim::sensor::{CameraRig, Observation};

/// Spare [`Observation`]s, shared by the threads of a build (module docs).
#[derive(Debug, Default)]
pub struct ObservationPool {
    free: Mutex<Vec<Observation>>,
}

/// A clone starts empty: the spares are a cache, not state.
impl Clone for ObservationPool {
    fn clone(&self) -> Self {
        ObservationPool::new()
    }
}

impl ObservationPool {
    /// Frames kept at most (a build's workers each hold one episode's frames at a time).
    pub const CAPACITY: usize = 64;

    /// An empty pool.
    pub fn new() -> Self {
        ObservationPool::default()
    }

    /// A frame of `rig`'s stitched size to render into: a spare one (its pixels stale, all about to be
    /// overwritten by the render) or a new zeroed one. A spare whose depth or instance buffer was
    /// dropped (a context frame keeps its colour only) gets that buffer back, zeroed.
    pub fn take(&self, rig: &CameraRig) -> Observation {
        let (w, h) = (rig.layout().width_px(), rig.layout().height_px());
        let spare = {
            let mut free = self.free.lock().unwrap_or_else(|e| e.into_inner());
            let at = free.iter().rposition(|o| (o.width_px, o.height_px) == (w, h));
            at.map(|i| free.swap_remove(i))
        };
        let Some(mut o) = spare else {
            return Observation::new(w, h);
        };
        let n = w as usize * h as usize;
        o.rgb.resize(3 * n, 0);
        o.depth_m.resize(n, 0.0);
        o.instance.resize(n, 0);
        o
    }

    /// Hands `frames` back for later [`ObservationPool::take`]s; beyond [`ObservationPool::CAPACITY`]
    /// they are dropped.
    pub fn give(&self, frames: impl IntoIterator<Item = Observation>) {
        let mut free = self.free.lock().unwrap_or_else(|e| e.into_inner());
        for f in frames {
            if free.len() >= Self::CAPACITY {
                break;
            }
            free.push(f);
        }
    }

    /// Frames waiting in the pool.
    pub fn len(&self) -> usize {
        self.free.lock().unwrap_or_else(|e| e.into_inner()).len()
    }

    /// The spares themselves (tests empty or inspect the pool).
    #[cfg(test)]
    pub(crate) fn free_for_tests(&self) -> std::sync::MutexGuard<'_, Vec<Observation>> {
        self.free.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Whether the pool holds no frame.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A recycled frame comes back at the rig's size with every buffer whole, also after its depth and
    /// ids were dropped; frames of another size are never handed out; the pool stops at its capacity.
    #[test]
    fn spares_come_back_whole_and_sized_for_the_rig() {
        let rig = CameraRig::preset("groundingvln").unwrap();
        let (w, h) = (rig.layout().width_px(), rig.layout().height_px());
        let n = (w * h) as usize;
        let pool = ObservationPool::new();
        let mut ctx = Observation::new(w, h);
        ctx.rgb[5] = 9;
        ctx.depth_m = Vec::new();
        ctx.instance = Vec::new();
        pool.give([Observation::new(7, 3), ctx]);
        assert_eq!(pool.len(), 2);
        let o = pool.take(&rig);
        assert_eq!((o.width_px, o.height_px), (w, h));
        assert_eq!((o.rgb.len(), o.depth_m.len(), o.instance.len()), (3 * n, n, n));
        assert_eq!(o.rgb[5], 9, "the spare itself, not a new frame");
        // only the 7x3 frame is left, which does not fit: a new frame
        let fresh = pool.take(&rig);
        assert_eq!((fresh.width_px, fresh.rgb[5]), (w, 0));
        assert_eq!(pool.len(), 1);
        pool.give((0..2 * ObservationPool::CAPACITY).map(|_| Observation::new(2, 2)));
        assert_eq!(pool.len(), ObservationPool::CAPACITY);
    }
}
