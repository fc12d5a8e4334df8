//! Shared colour palettes of the catalogue (sRGB).

use super::builder::mat;
use crate::scene::{Material, Pattern::*};

pub(crate) const WOOD: [Material; 5] = [
    mat(150, 105, 65, Planks),
    mat(110, 75, 45, Planks),
    mat(185, 150, 110, Planks),
    mat(90, 60, 40, Planks),
    mat(200, 175, 140, Planks),
];
pub(crate) const FABRIC: [Material; 6] = [
    mat(120, 130, 145, Fabric),
    mat(150, 60, 55, Fabric),
    mat(80, 105, 80, Fabric),
    mat(190, 180, 160, Fabric),
    mat(60, 70, 100, Fabric),
    mat(110, 100, 90, Fabric),
];
pub(crate) const METAL: [Material; 3] = [
    mat(170, 172, 175, Plain),
    mat(60, 60, 65, Plain),
    mat(200, 200, 205, Plain),
];
pub(crate) const WHITE_GOODS: [Material; 3] = [
    mat(235, 235, 232, Plain),
    mat(190, 192, 195, Plain),
    mat(45, 45, 48, Plain),
];
pub(crate) const PAINTED: [Material; 5] = [
    mat(240, 238, 230, Plain),
    mat(70, 90, 110, Plain),
    mat(120, 140, 110, Plain),
    mat(40, 40, 45, Plain),
    mat(200, 180, 150, Plain),
];
pub(crate) const CERAMIC: Material = mat(245, 245, 242, Plain);
pub(crate) const GLASS: Material = mat(170, 200, 215, Glass);
pub(crate) const DARK: Material = mat(25, 25, 28, Plain);
pub(crate) const STONE: [Material; 3] = [
    mat(200, 200, 195, Noise),
    mat(80, 80, 85, Noise),
    mat(225, 215, 195, Noise),
];
