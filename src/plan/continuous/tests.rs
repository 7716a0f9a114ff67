//! Unit tests of the continuous part.

use super::balanced_tumbles::tilted_in_balance;
use super::model::LegRule;
use super::*;

fn leg(walk: bool, d: Point) -> Leg {
    Leg { walk, d }
}

#[test]
fn tumble_legs_made_whole_in_balance_keep_their_sum() {
    // order_change's legs, and the same turned off the axes.
    for turn in [0.0, 30.0, -115.0] {
        let at = |x: f64, y: f64| crate::geometry::rotate(Point::new(x, y), turn);
        let legs = [
            leg(false, at(3.951, 0.0)),
            leg(true, at(-12.1, -3.7)),
            leg(false, at(1.698, 0.0)),
            leg(true, at(-1.9, 3.7)),
            leg(false, at(1.851, 0.0)),
        ];
        let b: Point = legs.iter().filter(|l| !l.walk).map(|l| l.d).sum();
        let variants = tilted_in_balance(&legs, 1e-4);
        assert!(variants.len() >= 2, "turned {turn}: {variants:?}");
        for fixed in &variants {
            let mut sum = Point::zeros();
            for &(k, rule) in fixed {
                let LegRule::Fixed(d) = rule else {
                    panic!("a fixed leg: {rule:?}")
                };
                assert!(!legs[k].walk, "walk legs stay free");
                let whole = (legs[k].d.norm() - 1e-9).ceil();
                assert!((d.norm() - whole).abs() < 1e-9, "{} tumbles", d.norm());
                sum += d;
            }
            assert!((sum - b).norm() < 1e-9, "sum {sum:?} against {b:?}");
        }
    }
    // Already whole, or not on one line: nothing to balance.
    let whole = [
        leg(false, Point::new(3.0, 0.0)),
        leg(true, Point::new(1.0, 1.0)),
        leg(false, Point::new(2.0, 0.0)),
    ];
    assert!(tilted_in_balance(&whole, 1e-4).is_empty());
    let apart = [
        leg(false, Point::new(3.5, 0.0)),
        leg(true, Point::new(1.0, 1.0)),
        leg(false, Point::new(0.0, 2.5)),
    ];
    assert!(tilted_in_balance(&apart, 1e-4).is_empty());
}
