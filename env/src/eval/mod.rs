//! Closed-loop evaluation: run a policy over an episode set and measure it.
mod episode_record;
mod episode_video;
mod evaluator;
mod grounding_diagnostics;

pub use episode_record::EpisodeRecord;
pub use episode_video::EpisodeVideo;
pub use evaluator::{episode_house_seed, EvalConfig, EvalReport, Evaluator};
pub use grounding_diagnostics::{DiagnosticsSummary, GroundingDiagnostics};

#[cfg(test)]
mod storey_tests;
