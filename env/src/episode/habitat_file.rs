//! Serde mirror of VLN-CE's episode and ground-truth files (Habitat frame), and the conversion to
//! and from our world-frame types. Private: [`super::EpisodeSet`] is the public face.

use std::collections::BTreeMap;
use std::fmt;

use gvln_sim::frames::{habitat_from_world, habitat_quat_from_heading, heading_from_habitat_quat, world_from_habitat};
use serde::{Deserialize, Deserializer, Serialize};

use super::{Episode, GroundTruth, Instruction, InstructionStyle, Subtask};

/// Version of our `info.gvln` extension object.
pub(super) const GVLN_FORMAT: u32 = 1;

#[derive(Serialize, Deserialize)]
pub(super) struct FileDoc {
    pub episodes: Vec<FileEpisode>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub instruction_vocab: Option<FileVocab>,
}

#[derive(Serialize, Deserialize)]
pub(super) struct FileVocab {
    pub word_list: Vec<String>,
}

#[derive(Serialize, Deserialize)]
pub(super) struct FileEpisode {
    #[serde(deserialize_with = "id_string")]
    pub episode_id: String,
    #[serde(default, deserialize_with = "opt_id_string", skip_serializing_if = "Option::is_none")]
    pub trajectory_id: Option<String>,
    pub scene_id: String,
    pub start_position: [f32; 3],
    pub start_rotation: [f64; 4],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub info: Option<FileInfo>,
    pub goals: Vec<FileGoal>,
    pub reference_path: Vec<[f32; 3]>,
    pub instruction: FileInstruction,
}

#[derive(Serialize, Deserialize)]
pub(super) struct FileInfo {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub geodesic_distance: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub role: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gvln: Option<GvlnExt>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct GvlnExt {
    pub format: u32,
    pub house_seed: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub storeys: Option<u32>,
    pub split: String,
    pub style: InstructionStyle,
    pub subtasks: Vec<Subtask>,
}

#[derive(Serialize, Deserialize)]
pub(super) struct FileGoal {
    pub position: [f32; 3],
    #[serde(default)]
    pub radius: Option<f32>,
}

#[derive(Serialize, Deserialize)]
pub(super) struct FileInstruction {
    pub instruction_text: String,
    #[serde(default)]
    pub instruction_tokens: Option<Vec<u32>>,
    #[serde(default, deserialize_with = "opt_id_string", skip_serializing_if = "Option::is_none")]
    pub instruction_id: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub language: Option<String>,
}

#[derive(Serialize, Deserialize)]
pub(super) struct FileGroundTruth {
    pub locations: Vec<[f32; 3]>,
    #[serde(default)]
    pub actions: Vec<u8>,
}

/// Ground-truth file: episode id -> trajectory.
pub(super) type FileGtDoc = BTreeMap<String, FileGroundTruth>;

struct IdVisitor;

impl serde::de::Visitor<'_> for IdVisitor {
    type Value = String;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("an id (string or integer)")
    }
    fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<String, E> {
        Ok(v.to_string())
    }
    fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<String, E> {
        Ok(v.to_string())
    }
    fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<String, E> {
        Ok(v.to_string())
    }
}

/// VLN-CE ids are ints or strings; habitat casts them to `str`.
fn id_string<'de, D: Deserializer<'de>>(d: D) -> Result<String, D::Error> {
    d.deserialize_any(IdVisitor)
}

fn opt_id_string<'de, D: Deserializer<'de>>(d: D) -> Result<Option<String>, D::Error> {
    struct OptVisitor;
    impl<'de> serde::de::Visitor<'de> for OptVisitor {
        type Value = Option<String>;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("an id (string or integer) or null")
        }
        fn visit_none<E: serde::de::Error>(self) -> Result<Self::Value, E> {
            Ok(None)
        }
        fn visit_unit<E: serde::de::Error>(self) -> Result<Self::Value, E> {
            Ok(None)
        }
        fn visit_some<D2: Deserializer<'de>>(self, d: D2) -> Result<Self::Value, D2::Error> {
            id_string(d).map(Some)
        }
    }
    d.deserialize_option(OptVisitor)
}

fn to_world(p: [f32; 3]) -> [f32; 3] {
    world_from_habitat(p.map(f64::from)).map(|v| v as f32)
}

fn to_habitat(p: [f32; 3]) -> [f32; 3] {
    habitat_from_world(p.map(f64::from)).map(|v| v as f32)
}

/// World-frame episode -> file record.
pub(super) fn episode_to_file(e: &Episode) -> FileEpisode {
    let i = &e.instruction;
    FileEpisode {
        episode_id: e.episode_id.clone(),
        trajectory_id: (!e.trajectory_id.is_empty()).then(|| e.trajectory_id.clone()),
        scene_id: e.scene_id.clone(),
        start_position: to_habitat(e.start_position_m),
        start_rotation: habitat_quat_from_heading(f64::from(e.start_heading_rad)),
        info: Some(FileInfo {
            geodesic_distance: e.geodesic_distance_m,
            role: None,
            gvln: Some(GvlnExt {
                format: GVLN_FORMAT,
                house_seed: e.house_seed,
                storeys: e.house_storeys,
                split: e.split.clone(),
                style: i.style,
                subtasks: i.subtasks.clone(),
            }),
        }),
        goals: vec![FileGoal {
            position: to_habitat(e.goal_position_m),
            radius: Some(e.goal_radius_m),
        }],
        reference_path: e.reference_path_m.iter().map(|&p| to_habitat(p)).collect(),
        instruction: FileInstruction {
            instruction_text: i.text.clone(),
            instruction_tokens: Some(i.tokens.clone()),
            instruction_id: i.instruction_id.clone(),
            language: i.language.clone(),
        },
    }
}

/// File record -> world-frame episode. `default_split` is used when the record has no `gvln`
/// extension. Errors name the field, relative to the episode.
pub(super) fn episode_from_file(f: FileEpisode, default_split: &str) -> Result<Episode, String> {
    let heading = heading_from_habitat_quat(f.start_rotation).map_err(|e| format!("start_rotation: {e}"))?;
    let goal = f
        .goals
        .first()
        .ok_or_else(|| "goals: is empty (one goal expected)".to_string())?;
    let radius = goal
        .radius
        .ok_or_else(|| "goals[0].radius: is missing or null".to_string())?;
    let (geodesic, role_present, ext) = match f.info {
        Some(info) => (info.geodesic_distance, info.role.is_some(), info.gvln),
        None => (None, false, None),
    };
    if let Some(ext) = &ext {
        if ext.format != GVLN_FORMAT {
            return Err(format!(
                "info.gvln.format: = {} is not the supported version {GVLN_FORMAT}",
                ext.format
            ));
        }
    }
    let fi = f.instruction;
    let style = match &ext {
        Some(ext) => ext.style,
        None if role_present || fi.language.is_some() || fi.instruction_id.is_some() => InstructionStyle::Rxr,
        None => InstructionStyle::R2r,
    };
    let (house_seed, house_storeys, split, subtasks) = match ext {
        Some(ext) => (ext.house_seed, ext.storeys, ext.split, ext.subtasks),
        None => (None, None, default_split.to_string(), Vec::new()),
    };
    Ok(Episode {
        episode_id: f.episode_id,
        trajectory_id: f.trajectory_id.unwrap_or_default(),
        scene_id: f.scene_id,
        house_seed,
        house_storeys,
        split,
        start_position_m: to_world(f.start_position),
        start_heading_rad: heading as f32,
        goal_position_m: to_world(goal.position),
        goal_radius_m: radius,
        reference_path_m: f.reference_path.into_iter().map(to_world).collect(),
        geodesic_distance_m: geodesic,
        instruction: Instruction {
            text: fi.instruction_text,
            tokens: fi.instruction_tokens.unwrap_or_default(),
            style,
            subtasks,
            instruction_id: fi.instruction_id,
            language: fi.language,
        },
    })
}

pub(super) fn gt_to_file(g: &GroundTruth) -> FileGroundTruth {
    FileGroundTruth {
        locations: g.locations_m.iter().map(|&p| to_habitat(p)).collect(),
        actions: g.actions.clone(),
    }
}

pub(super) fn gt_from_file(g: FileGroundTruth) -> GroundTruth {
    GroundTruth {
        locations_m: g.locations.into_iter().map(to_world).collect(),
        actions: g.actions,
    }
}
