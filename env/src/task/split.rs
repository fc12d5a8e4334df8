//! [`Split`]: disjoint house-seed ranges, as R2R-CE splits scenes.

use serde::{Deserialize, Serialize};

use crate::error::{EnvError, Result};

/// First house seed of the unseen-validation range: far from the training range so the two never
/// meet whatever the configured sizes.
pub const VAL_UNSEEN_HOUSE_BASE: u64 = 1_000_000;
/// First house seed of the test range.
pub const TEST_HOUSE_BASE: u64 = 2_000_000;

/// A dataset split.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// Training houses `0..train_houses`.
    Train,
    /// Training houses, episodes sampled with a different stream than `train`.
    ValSeen,
    /// Houses never used in training: `VAL_UNSEEN_HOUSE_BASE..+val_unseen_houses`.
    ValUnseen,
    /// Held-out houses: `TEST_HOUSE_BASE..+test_houses`.
    Test,
}

impl Split {
    /// Every split.
    pub const ALL: [Split; 4] = [Split::Train, Split::ValSeen, Split::ValUnseen, Split::Test];

    /// The split's name as VLN-CE spells it.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::ValSeen => "val_seen",
            Split::ValUnseen => "val_unseen",
            Split::Test => "test",
        }
    }

    /// Parse a split name; the error lists the valid names.
    pub fn parse(name: &str) -> Result<Split> {
        Split::ALL
            .into_iter()
            .find(|s| s.name() == name)
            .ok_or_else(|| EnvError::Config {
                field: "split".into(),
                reason: format!("unknown split {name:?}; expected one of train, val_seen, val_unseen, test"),
            })
    }

    /// A tag mixed into episode sampling seeds so `train` and `val_seen` draw different episodes
    /// from the same houses.
    pub fn stream_tag(self) -> u64 {
        match self {
            Split::Train => 0x7472_6169_6e00_0001,
            Split::ValSeen => 0x7661_6c73_6565_6e02,
            Split::ValUnseen => 0x7661_6c75_6e73_6e03,
            Split::Test => 0x7465_7374_0000_0004,
        }
    }

    /// The `index`-th house seed of this split, given the number of houses in its range.
    pub fn house_seed(self, index: u64, houses_in_split: u64) -> u64 {
        let i = index % houses_in_split.max(1);
        match self {
            Split::Train | Split::ValSeen => i,
            Split::ValUnseen => VAL_UNSEEN_HOUSE_BASE + i,
            Split::Test => TEST_HOUSE_BASE + i,
        }
    }
}

impl std::fmt::Display for Split {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn house_ranges_are_disjoint() {
        let train: std::collections::HashSet<u64> = (0..5000).map(|i| Split::Train.house_seed(i, 5000)).collect();
        for s in [Split::ValUnseen, Split::Test] {
            assert!(
                (0..5000).all(|i| !train.contains(&s.house_seed(i, 5000))),
                "{s} overlaps train"
            );
        }
        assert_eq!(Split::ValSeen.house_seed(3, 10), Split::Train.house_seed(3, 10));
        assert_ne!(Split::ValSeen.stream_tag(), Split::Train.stream_tag());
    }

    #[test]
    fn names_round_trip_and_bad_name_lists_choices() {
        for s in Split::ALL {
            assert_eq!(Split::parse(s.name()).unwrap(), s);
        }
        let e = Split::parse("valunseen").unwrap_err().to_string();
        assert!(e.contains("val_unseen") && e.contains("valunseen"), "{e}");
    }
}
