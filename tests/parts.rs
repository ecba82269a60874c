//! The parts-based crane: the state layout computed from the parts, the named accessors,
//! the topology table, the drive table assembled from the parts' own tables, the names
//! the generator emits, and model-building errors as typed kinds.

use knuckle::sim::crane::{LAYOUT, PARTS};
use knuckle::sim::layout::{state_names, MECHANICS_STATES};
use knuckle::sim::parameters::{DriveValues, Group, DRIVE_PARAMETERS, NDRIVE};
use knuckle::sim::topology::{DriveConnection, TOPOLOGY};
use knuckle::sim::{CraneModel, CraneState, ModelError, Motor, PartId, StateVector, STATE_DIM};
use knuckle::specs::knuckle_boom::{self, Configuration};

#[test]
fn the_layout_is_the_parts_slices_end_to_end() {
    // Mechanics (q, p), a current per drive, two PID states per speed and per position
    // controller: 6 + 3 + 6 + 6.
    assert_eq!(STATE_DIM, 21);
    let mut offset = 0;
    for (slot, part) in LAYOUT.iter().zip(PARTS) {
        assert_eq!(slot.part, part);
        assert_eq!(slot.offset, offset, "{part:?} starts where the one before ends");
        assert_eq!(slot.len, part.states().len());
        offset += slot.len;
    }
    assert_eq!(offset, STATE_DIM);
    assert_eq!(LAYOUT[0].len, MECHANICS_STATES.len());
    let names = state_names();
    assert_eq!(names.len(), STATE_DIM);
    let mut unique: Vec<&String> = names.iter().map(|(n, _)| n).collect();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), STATE_DIM, "state names are unique: {names:?}");
    assert_eq!(names[LAYOUT[1].offset], ("lower drive.motor_current".to_string(), "A"));
}

#[test]
fn named_accessors_read_and_write_each_parts_slice() {
    let mut x = StateVector::zeros();
    for (i, m) in Motor::ALL.into_iter().enumerate() {
        x.set_motor_current(m, 1.0 + i as f64);
        x.part_mut(PartId::SpeedController(m)).copy_from_slice(&[10.0 + i as f64, 20.0 + i as f64]);
        x.part_mut(PartId::PositionController(m)).copy_from_slice(&[30.0 + i as f64, 40.0 + i as f64]);
    }
    x.set_q(&[0.1, 0.2, 0.3].into());
    x.set_p(&[1.1, 1.2, 1.3].into());
    for (i, m) in Motor::ALL.into_iter().enumerate() {
        assert_eq!(x.part(PartId::Drive(m)), &[1.0 + i as f64]);
        assert_eq!(x.motor_current(m), 1.0 + i as f64);
        assert_eq!(x.speed_controller(m).integral, 10.0 + i as f64);
        assert_eq!(x.speed_controller(m).derivative_state, 20.0 + i as f64);
        assert_eq!(x.position_controller(m).integral, 30.0 + i as f64);
    }
    assert_eq!(x.part(PartId::Mechanics), &[0.1, 0.2, 0.3, 1.1, 1.2, 1.3]);
    // Every value was written by exactly one accessor: 21 distinct values.
    let mut values: Vec<f64> = x.iter().copied().collect();
    values.sort_by(f64::total_cmp);
    values.dedup();
    assert_eq!(values.len(), STATE_DIM);
}

#[test]
fn the_topology_connects_motors_links_and_coordinates() {
    use knuckle_boom::{coordinate, link};
    for (row, m) in TOPOLOGY.iter().zip(Motor::ALL) {
        assert_eq!(row.motor, m);
        assert_eq!(Motor::from_name(m.name()), Some(m));
    }
    let DriveConnection::Screw(lower) = Motor::Lower.topology().drive else { panic!("the lower motor runs a screw") };
    assert_eq!((lower.link, lower.gear_ratio, lower.count), (link::lower_actuator, "LAGR", Some("n_lower")));
    assert_eq!(Motor::Upper.topology().link(), Some(link::upper_actuator));
    assert_eq!(Motor::Slew.topology().drive, DriveConnection::Slew);
    assert_eq!(
        Motor::ALL.map(|m| m.topology().coordinate),
        [coordinate::theta2, coordinate::theta3, coordinate::theta1]
    );
    // The built model takes its gear ratios and counts through the table.
    let model = CraneModel::thesis("long", 16.0).unwrap();
    assert_eq!(model.lower.gear_ratio, model.get("LAGR").unwrap());
    assert_eq!(model.upper.gear_ratio, model.get("UAGR").unwrap());
    assert_eq!(model.lower.count, model.get("n_lower").unwrap());
    assert_eq!(model.upper.count, 1.0);
}

#[test]
fn the_drive_table_is_the_parts_tables_with_one_default_each() {
    let mut expected = 0;
    for g in Group::ALL {
        assert_eq!(g.offset(), expected);
        for (i, p) in g.table().iter().enumerate() {
            assert_eq!(DRIVE_PARAMETERS[g.offset() + i], *p);
        }
        expected += g.table().len();
    }
    assert_eq!(expected, NDRIVE);
    let mut names: Vec<&str> = DRIVE_PARAMETERS.iter().map(|p| p.name).collect();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), NDRIVE, "no name twice");
    for p in &DRIVE_PARAMETERS {
        assert!(p.default >= p.range[0] && p.default <= p.range[1], "{} default inside its range", p.name);
        assert!(!p.unit.is_empty() && !p.description.is_empty());
    }
    // The thesis constants of the parts are the table's defaults (one place each).
    let d = DriveValues::defaults();
    let v = |name: &str| d.0[DRIVE_PARAMETERS.iter().position(|p| p.name == name).unwrap()];
    assert_eq!(knuckle::drives::motor::DcMotor::RE50.resistance, v("RE50TR"));
    assert_eq!(knuckle::control::speed::CurrentLimiter::TABLE_4_1.limit, v("C_Limit"));
    let t42 = knuckle::control::speed::SpeedControllerParameters::table_4_2(36.0, 5688.0);
    assert_eq!((t42.gain, t42.integral_time, t42.hold_time), (v("K"), v("Ti"), v("HoldTime")));
    assert_eq!(knuckle::drives::actuator::Friction::SCREW_TABLE_6_2.coulomb_coefficient, v("TS_mu_c"));
    assert_eq!(knuckle::drives::slew_drive::SlewDrive::lab_crane().normal_force, v("SR_FN"));
    assert_eq!(knuckle::drives::slew_drive::SlewDrive::lab_crane().gear_ratio, 186.0, "E.1's BGR from the spec");
}

#[test]
fn the_generator_emits_the_specs_names() {
    for (i, p) in knuckle_boom::PARAMETERS.iter().enumerate() {
        assert_eq!(knuckle_boom::SPEC.parameter_index(p.name), Some(i));
    }
    assert_eq!(knuckle_boom::SPEC.parameter_index("LAGR"), Some(knuckle_boom::param::LAGR));
    assert_eq!(knuckle_boom::SPEC.parameter_index("m0"), Some(knuckle_boom::param::m0));
    assert_eq!(knuckle_boom::SPEC.point_index("tip"), Some(knuckle_boom::point::tip));
    assert_eq!(knuckle_boom::SPEC.link_index("upper_actuator"), Some(knuckle_boom::link::upper_actuator));
    assert_eq!(knuckle_boom::SPEC.coordinates[knuckle_boom::coordinate::theta3], "theta3");
    let names: Vec<&str> = Configuration::ALL.iter().map(|c| c.name()).collect();
    assert_eq!(names, ["long", "short"]);
    for c in Configuration::ALL {
        assert_eq!(Configuration::from_name(c.name()), Some(*c));
        assert_eq!(c.info().name, c.name());
    }
    assert_eq!(Configuration::from_name("medium"), None);
}

#[test]
fn model_errors_are_typed_kinds() {
    assert!(matches!(CraneModel::thesis("medium", 16.0), Err(ModelError::UnknownConfiguration(c)) if c == "medium"));
    let mut model = CraneModel::thesis("short", 16.0).unwrap();
    match model.set("LAGRR", 3.0) {
        Err(ModelError::UnknownParameter { name, suggestions }) => {
            assert_eq!(name, "LAGRR");
            assert_eq!(suggestions[0], "LAGR");
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(model.set("C_Limit", -1.0), Err(ModelError::InvalidParameter { name, .. }) if name == "C_Limit"));
    assert!(matches!(model.set("m2", -5.0), Err(ModelError::InvalidParameter { name, .. }) if name == "m2"));
    // A failed override leaves the model as it was.
    assert_eq!(model.get("C_Limit"), Some(7.1));
    // Bad poses: outside a stroke (E.1's A2Max = 913 mm), or where a link degenerates.
    let q = nalgebra::Vector3::new(0.0, 45f64.to_radians(), -20f64.to_radians());
    match model.check_pose(q) {
        Err(ModelError::OutsideStroke { link, length, stroke }) => {
            assert_eq!(link, knuckle_boom::link::upper_actuator);
            assert!(length > stroke[1] && (stroke[1] - 0.913).abs() < 1e-12, "{length} m");
        }
        other => panic!("{other:?}"),
    }
    assert!(model.check_pose(nalgebra::Vector3::new(0.0, 45f64.to_radians(), -45f64.to_radians())).is_ok());
    assert!(matches!(
        model.check_pose(nalgebra::Vector3::new(f64::NAN, 0.0, 0.0)),
        Err(ModelError::PoseNotEvaluable(_))
    ));
}
