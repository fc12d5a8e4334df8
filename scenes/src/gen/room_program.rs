//! What furniture each room kind gets: `(category, probability, most copies)`, biggest first.

use crate::scene::RoomKind;

/// One line of a room programme.
pub(crate) type Line = (&'static str, f32, u8);

/// The programme of a room kind; probabilities are scaled by `HouseSpec::furniture_density`.
pub(crate) fn program(kind: RoomKind, has_dining_room: bool) -> Vec<Line> {
    use RoomKind::*;
    let mut p: Vec<Line> = match kind {
        LivingRoom => vec![
            ("sofa", 0.95, 1),
            ("tv stand", 0.8, 1),
            ("piano", 0.15, 1),
            ("fireplace", 0.2, 1),
            ("armchair", 0.6, 2),
            ("bookshelf", 0.4, 1),
            ("cabinet", 0.25, 1),
            ("bench", 0.1, 1),
            ("side table", 0.3, 1),
            ("floor lamp", 0.6, 1),
            ("plant", 0.6, 2),
            ("fan", 0.15, 1),
            ("rug", 0.6, 1),
            ("painting", 0.9, 2),
            ("clock", 0.3, 1),
            ("window", 1.0, 2),
        ],
        Kitchen => vec![
            ("fridge", 0.95, 1),
            ("oven", 0.9, 1),
            ("sink", 0.95, 1),
            ("counter", 0.9, 3),
            ("dishwasher", 0.5, 1),
            ("cabinet", 0.3, 1),
            ("stool", 0.3, 2),
            ("bin", 0.5, 1),
            ("plant", 0.2, 1),
            ("clock", 0.4, 1),
            ("painting", 0.3, 1),
            ("window", 1.0, 1),
        ],
        DiningRoom => vec![
            ("dining table", 1.0, 1),
            ("cabinet", 0.5, 1),
            ("bench", 0.2, 1),
            ("plant", 0.4, 1),
            ("rug", 0.3, 1),
            ("painting", 0.9, 2),
            ("clock", 0.3, 1),
            ("window", 1.0, 2),
        ],
        Bedroom => vec![
            ("bed", 1.0, 1),
            ("wardrobe", 0.8, 1),
            ("dresser", 0.6, 1),
            ("desk", 0.2, 1),
            ("armchair", 0.2, 1),
            ("bookshelf", 0.15, 1),
            ("plant", 0.3, 1),
            ("bin", 0.2, 1),
            ("fan", 0.2, 1),
            ("rug", 0.4, 1),
            ("painting", 0.8, 2),
            ("mirror", 0.3, 1),
            ("clock", 0.2, 1),
            ("window", 1.0, 1),
        ],
        Bathroom => vec![
            ("bathtub", 0.5, 1),
            ("shower", 0.5, 1),
            ("toilet", 1.0, 1),
            ("sink", 1.0, 1),
            ("towel rack", 0.6, 1),
            ("cabinet", 0.2, 1),
            ("bin", 0.5, 1),
            ("plant", 0.1, 1),
            ("window", 0.6, 1),
        ],
        Office => vec![
            ("desk", 1.0, 1),
            ("bookshelf", 0.8, 1),
            ("shelf", 0.5, 1),
            ("cabinet", 0.4, 1),
            ("armchair", 0.2, 1),
            ("floor lamp", 0.3, 1),
            ("plant", 0.5, 1),
            ("bin", 0.4, 1),
            ("fan", 0.2, 1),
            ("painting", 0.7, 1),
            ("clock", 0.4, 1),
            ("window", 1.0, 1),
        ],
        Hallway => vec![
            ("bench", 0.3, 1),
            ("shelf", 0.3, 1),
            ("cabinet", 0.3, 1),
            ("plant", 0.3, 1),
            ("rug", 0.3, 1),
            ("painting", 0.6, 2),
            ("mirror", 0.3, 1),
            ("clock", 0.3, 1),
        ],
        Laundry => vec![
            ("washing machine", 1.0, 1),
            ("clothes dryer", 0.8, 1),
            ("sink", 0.4, 1),
            ("shelf", 0.5, 1),
            ("cabinet", 0.4, 1),
            ("bin", 0.4, 1),
            ("window", 0.8, 1),
        ],
        Other => vec![("cabinet", 0.5, 1), ("plant", 0.5, 1)],
    };
    if kind == Kitchen && !has_dining_room {
        p.insert(4, ("dining table", 0.6, 1));
    }
    p
}
