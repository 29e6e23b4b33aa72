use super::*;

fn data(rel: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join(rel)
}

/// FK equals the independent library's check vectors (yourdfpy, rounded
/// to 1e-9 m) at every check posture, in limits or not.
#[test]
fn fk_equals_the_check_vectors_of_ur5e_panda_and_gen3() {
    for arm in ["ur5e", "panda", "gen3"] {
        let checks: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(data(&format!("{arm}/fk_checks.json"))).unwrap(),
        )
        .unwrap();
        let (base, tip) = (
            checks["base"].as_str().unwrap(),
            checks["tip"].as_str().unwrap(),
        );
        let chain = load(
            &data(&format!("{arm}/{}", checks["urdf"].as_str().unwrap())),
            base,
            tip,
        )
        .unwrap();
        let names: Vec<&str> = checks["joints"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        assert_eq!(chain.joint_names(), names, "{arm}: joint order");
        let list = checks["checks"].as_array().unwrap();
        assert!(list.len() >= 6, "{arm}");
        for c in list {
            let q: Vec<f64> = c["q"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            let want: Vec<f64> = c["tip_position_m"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            let mut x = [0.0; 3];
            chain.fk(&q, &mut x);
            let d = (0..3).map(|i| (x[i] - want[i]).abs()).fold(0.0, f64::max);
            assert!(d <= 1e-9, "{arm} at {q:?}: {x:?} vs {want:?} ({d:e} m)");
            let inside = q
                .iter()
                .zip(&chain.limits)
                .all(|(v, [lo, hi])| v >= lo && v <= hi);
            assert_eq!(
                inside,
                c["in_limits"].as_bool().unwrap(),
                "{arm} at {q:?}: in_limits"
            );
        }
    }
}

#[test]
fn limits_velocity_and_continuous_joints_come_from_the_file() {
    let gen3 = load(&data("gen3/gen3.urdf"), "base_link", "tool_frame").unwrap();
    assert_eq!(gen3.dof(), 7);
    assert_eq!(gen3.limits[0], [-PI, PI], "continuous joint_1");
    assert!(
        (gen3.limits[1][1] - 2.24).abs() < 0.01,
        "{:?}",
        gen3.limits[1]
    );
    assert!(gen3.velocity.iter().all(|v| *v > 1.0));
    let ur = load(&data("ur5e/ur5e.urdf"), "base_link", "tool0").unwrap();
    assert_eq!(ur.limits[2], [-PI, PI]);
    assert_eq!(ur.velocity, vec![PI; 6]);
}

const GOOD: &str = r#"<robot name="t">
  <link name="a"/><link name="b"/><link name="c"/><link name="d"/>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="2" effort="1"/></joint>
  <joint name="j2" type="prismatic"><parent link="b"/><child link="c"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.3" velocity="0.5" effort="1"/></joint>
  <joint name="fixed_tip" type="fixed"><parent link="c"/><child link="d"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/></joint>
</robot>"#;

#[test]
fn a_prismatic_joint_slides_along_its_axis_and_fixed_joints_fold_in() {
    let c = parse(GOOD, "a", "d").unwrap();
    assert_eq!(c.dof(), 2);
    let mut x = [0.0; 3];
    c.fk(&[0.0, 0.0], &mut x);
    assert!(
        (x[0] - 0.2).abs() < 1e-15 && x[1].abs() < 1e-15 && (x[2] - 0.15).abs() < 1e-15,
        "{x:?}"
    );
    c.fk(&[std::f64::consts::FRAC_PI_2, 0.1], &mut x);
    // j1 turns the slide's +x into +y.
    assert!(
        x[0].abs() < 1e-12 && (x[1] - 0.3).abs() < 1e-12 && (x[2] - 0.15).abs() < 1e-12,
        "{x:?}"
    );
    assert_eq!(c.limits, vec![[-1.0, 1.0], [0.0, 0.3]]);
    assert_eq!(c.velocity, vec![2.0, 0.5]);
    assert!(c.max_reach() >= 0.1 + 0.2 + 0.05 + 0.3 - 1e-12);
}

fn problem(text: &str, base: &str, tip: &str) -> String {
    parse(text, base, tip).unwrap_err().to_string()
}

#[test]
fn every_bad_file_is_an_error_that_names_what_is_wrong() {
    let cases: Vec<(String, &str, &str, &str)> = vec![
        ("<robot".into(), "a", "d", "not a URDF"),
        (GOOD.into(), "a", "zz", "no link named 'zz' (the tip)"),
        (GOOD.into(), "nowhere", "d", "no link named 'nowhere' (the base)"),
        (GOOD.into(), "c", "b", "no chain from 'c' to 'b'"),
        (
            GOOD.replace(r#"<limit lower="-1" upper="1" velocity="2" effort="1"/>"#, ""),
            "a",
            "d",
            "joint 'j1' (revolute) has no usable <limit>",
        ),
        (
            GOOD.replace(r#"<limit lower="0" upper="0.3""#, r#"<limit lower="0.3" upper="0.3""#),
            "a",
            "d",
            "joint 'j2' (prismatic) has no usable <limit>",
        ),
        (GOOD.replace(r#"<axis xyz="0 0 1"/>"#, r#"<axis xyz="0 0 0"/>"#), "a", "d", "joint 'j1': its axis [0.0, 0.0, 0.0] is not a finite, non-zero vector"),
        (GOOD.replace(r#"<axis xyz="0 0 1"/>"#, r#"<axis xyz="0 nan 1"/>"#), "a", "d", "joint 'j1': its axis"),
        (GOOD.replace(r#"<origin xyz="0.2 0 0""#, r#"<origin xyz="0.2 inf 0""#), "a", "d", "joint 'j2': its origin has a non-finite value"),
        (
            GOOD.replace(r#"<axis xyz="1 0 0"/>"#, r#"<axis xyz="1 0 0"/><mimic joint="j1"/>"#),
            "a",
            "d",
            "joint 'j2' mimics 'j1'",
        ),
        (GOOD.replace(r#"type="prismatic""#, r#"type="floating""#), "a", "d", "joint 'j2' is floating"),
        (
            GOOD.replace("</robot>", r#"<joint name="back" type="fixed"><parent link="d"/><child link="b"/></joint></robot>"#),
            "a",
            "d",
            "link 'b' is the child of two joints ('j1' and 'back')",
        ),
        (
            GOOD.replace(r#"<parent link="a"/><child link="b"/>"#, r#"<parent link="d"/><child link="b"/>"#),
            "a",
            "d",
            "form a loop",
        ),
        (GOOD.into(), "c", "d", "no actuated joint between 'c' and 'd'"),
    ];
    for (text, base, tip, want) in cases {
        let e = problem(&text, base, tip);
        assert!(e.contains(want), "want {want:?}, got: {e}");
    }
    let e = load(std::path::Path::new("/nonexistent/arm.urdf"), "a", "b")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("/nonexistent/arm.urdf") && e.contains("cannot read"),
        "{e}"
    );
}
