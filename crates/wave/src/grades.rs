//! Wind speed grades (paper Table I, with the WMO Beaufort bounds) and ship speed grades
//! (Table II).
//!
//! Table I as printed has typos (grade 7 reads 12.9-17.1, grade 8 17.4-20.7); the WMO Beaufort
//! scale bounds used here fix them (design section 3). The paper's Figure 4 speeds 15.5, 19.0,
//! 22.5 and 26.5 m/s are the midpoints of grades 7-10. Grade 12 (hurricane force) has no upper
//! bound; its representative speed is taken as 35.0 m/s, a documented choice.

use crate::error::{ModelError, Param};

/// Wind speed range of one grade, m/s (10 m above sea level).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindGrade {
    /// Grade number, 1..=12.
    pub grade: u8,
    /// Lower bound, m/s.
    pub min_mps: f64,
    /// Upper bound, m/s (`f64::INFINITY` for grade 12).
    pub max_mps: f64,
    /// Representative speed: the range midpoint, or 35.0 m/s for grade 12.
    pub speed_mps: f64,
}

const fn grade(grade: u8, min_mps: f64, max_mps: f64) -> WindGrade {
    WindGrade {
        grade,
        min_mps,
        max_mps,
        speed_mps: (min_mps + max_mps) / 2.0,
    }
}

/// Table I with the WMO Beaufort bounds, grades 1..=12.
pub const WIND_GRADES: [WindGrade; 12] = [
    grade(1, 0.3, 1.5),
    grade(2, 1.6, 3.3),
    grade(3, 3.4, 5.4),
    grade(4, 5.5, 7.9),
    grade(5, 8.0, 10.7),
    grade(6, 10.8, 13.8),
    grade(7, 13.9, 17.1),
    grade(8, 17.2, 20.7),
    grade(9, 20.8, 24.4),
    grade(10, 24.5, 28.4),
    grade(11, 28.5, 32.6),
    WindGrade {
        grade: 12,
        min_mps: 32.7,
        max_mps: f64::INFINITY,
        speed_mps: 35.0,
    },
];

/// Ship speed grades 1..=5 of Table II, km/h.
pub const SHIP_SPEED_GRADES_KMH: [f64; 5] = [5.0, 10.0, 20.0, 30.0, 50.0];

/// The wind grade `g` (1 to 12).
pub fn wind_grade(g: i64) -> Result<WindGrade, ModelError> {
    usize::try_from(g.saturating_sub(1))
        .ok()
        .and_then(|i| WIND_GRADES.get(i).copied())
        .ok_or(ModelError::OutOfRange {
            param: Param::WindGrade,
            value: g as f64,
            allowed: "1 to 12",
        })
}

/// Representative wind speed of grade `g`, m/s.
pub fn wind_speed_of_grade_mps(g: i64) -> Result<f64, ModelError> {
    wind_grade(g).map(|w| w.speed_mps)
}

/// Ship speed of grade `g` (1 to 5), m/s.
pub fn ship_speed_of_grade_mps(g: i64) -> Result<f64, ModelError> {
    usize::try_from(g.saturating_sub(1))
        .ok()
        .and_then(|i| SHIP_SPEED_GRADES_KMH.get(i).copied())
        .map(kmh_to_mps)
        .ok_or(ModelError::OutOfRange {
            param: Param::SpeedGrade,
            value: g as f64,
            allowed: "1 to 5",
        })
}

/// km/h to m/s.
pub fn kmh_to_mps(kmh: f64) -> f64 {
    kmh / 3.6
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figure_four_speeds_are_grades_seven_to_ten() {
        for (g, u) in [(7, 15.5), (8, 18.95), (9, 22.6), (10, 26.45)] {
            let got = wind_speed_of_grade_mps(g).expect("grade in range");
            assert!((got - u).abs() < 1e-9, "grade {g}: {got}");
        }
    }

    #[test]
    fn grades_are_contiguous_and_ordered() {
        for w in WIND_GRADES.windows(2) {
            assert!((w[1].min_mps - w[0].max_mps - 0.1).abs() < 1e-9);
        }
    }

    #[test]
    fn out_of_range_grades_are_errors() {
        assert!(wind_speed_of_grade_mps(0).is_err());
        assert!(wind_speed_of_grade_mps(13).is_err());
        assert!(ship_speed_of_grade_mps(6).is_err());
        assert!((ship_speed_of_grade_mps(4).expect("ok") - 30.0 / 3.6).abs() < 1e-12);
    }
}
