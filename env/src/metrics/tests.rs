//! Tests of the episode metrics and summaries.
