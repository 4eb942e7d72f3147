"""``planner export``: every format read back with its own reader and compared with
``Solution.sample`` (to 1e-9), the derived quantities against pinocchio computed another way.

The motions are the synthetic Talos results of tests/conftest.py (no solver): with planned
torques (full dynamics; trapezoidal and Hermite-Simpson) and without (centroidal: the torques
are inverse dynamics). Readers: ``csv`` and ``json`` of the standard library, PyYAML,
``pyarrow.parquet``, ``mcap``'s reader with the messages decoded by ``protobuf`` from the
schemas the file carries, and Rerun's own RRD reader. One small real solve (talos_sway, 3
knots per phase) goes through the command line.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from conftest import synthetic_solution

import robots
from planner.cli import main
from planner.errors import ExportError
from planner.export import FORMATS, default_path, export
from planner.export.joint_trajectory import yaml_float
from planner.export.samples import MAX_SAMPLES, control_samples, sample_times
from planner.export.scene import link_frames, visuals
from planner.files import atomic_path
from planner.solution import Solution

ROBOT = robots.load("talos")
RATE = 20.0  # Hz: 41 samples over the 2 s motion, knots every 50 ms
TOL = 1e-9
# trajectory_msgs/msg/JointTrajectory and what it is made of (ROS 2 message definitions)
MESSAGES = {
    "trajectory_msgs/JointTrajectory": {"header": "std_msgs/Header", "joint_names": "string[]",
                                        "points": "trajectory_msgs/JointTrajectoryPoint[]"},
    "trajectory_msgs/JointTrajectoryPoint": {"positions": "float64[]", "velocities": "float64[]",
                                             "accelerations": "float64[]", "effort": "float64[]",
                                             "time_from_start": "builtin_interfaces/Duration"},
    "std_msgs/Header": {"stamp": "builtin_interfaces/Time", "frame_id": "string"},
    "builtin_interfaces/Time": {"sec": "int32", "nanosec": "uint32"},
    "builtin_interfaces/Duration": {"sec": "int32", "nanosec": "uint32"},
}  # fmt: skip


def run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def full() -> Solution:
    return synthetic_solution(ROBOT, 41, 2.0)


@pytest.fixture(scope="module")
def centroidal() -> Solution:
    return synthetic_solution(ROBOT, 41, 2.0, full=False)


@pytest.fixture(scope="module")
def written(full, tmp_path_factory) -> dict:
    """Every format of ``full`` at :data:`RATE` (and the joint trajectory as YAML too)."""
    out = tmp_path_factory.mktemp("export")
    paths = {name: out / f"sway{fmt.suffix}" for name, fmt in FORMATS.items()}
    for name, path in paths.items():
        samples = export(full, path, name, RATE, ROBOT)
    paths["yaml"] = out / "sway.yaml"
    export(full, paths["yaml"], "joint_trajectory", RATE, ROBOT)
    return {"paths": paths, "samples": samples, "reference": full.sample(samples.t, ROBOT.model)}


def reference_columns(solution: Solution, times: np.ndarray) -> dict[str, np.ndarray]:
    """The flat columns that ``Solution.sample`` gives: q, v, a, tau, the sole wrenches."""
    sampled = solution.sample(times, ROBOT.model)
    names = control_samples(solution, ROBOT, RATE)
    out = {"time": times}
    for key in ("q", "v", "a", "tau"):
        out.update(zip(names[key].columns(), sampled[key].T, strict=True))
    for c, w in sampled["wrenches"].items():
        out.update(zip(names[f"wrench_sole.{c}"].columns(), w.T, strict=True))
    return out


def assert_columns(got: dict[str, np.ndarray], samples, solution: Solution) -> None:
    """``got`` holds every column of ``samples`` (NaN where they are), to 1e-9, and those of
    ``Solution.sample``."""
    for column, _, values in samples.flat():
        assert column in got, column
        np.testing.assert_allclose(np.asarray(got[column], float), values.astype(float), rtol=0, atol=TOL,
                                   err_msg=column)  # fmt: skip
    for column, values in reference_columns(solution, samples.t).items():
        np.testing.assert_allclose(np.asarray(got[column], float), values, rtol=0, atol=TOL, err_msg=column)


# ---------------------------------------------------------------- the samples themselves
def test_the_times_are_the_rate_grid_to_the_end() -> None:
    assert np.allclose(sample_times(0.0, 2.0, 20.0), np.arange(41) / 20.0, rtol=0, atol=1e-15)
    assert len(sample_times(0.0, 2.0, 30.0)) == 61 and len(sample_times(0.0, 0.999, 2.0)) == 2
    assert len(sample_times(0.0, 2.4, 100.0)) == 241  # 2.4 * 100 is 239.99999999999997


@pytest.mark.parametrize("rate", [0.0, -5.0, math.nan, math.inf, "fast", MAX_SAMPLES * 10.0])
def test_a_bad_rate_is_named(full, tmp_path, rate) -> None:
    with pytest.raises(ExportError) as error:
        export(full, tmp_path / "x.csv", "csv", rate, ROBOT)
    assert error.value.name == "rate" and not (tmp_path / "x.csv").exists()


def test_an_unknown_format_is_named(full, tmp_path) -> None:
    with pytest.raises(ExportError) as error:
        export(full, tmp_path / "x.txt", "xlsx", RATE, ROBOT)
    assert error.value.name == "format" and "csv" in str(error.value)


@pytest.mark.parametrize("scheme", ["trapezoidal", "hermite-simpson"])
def test_planned_torques_follow_the_schemes_interpolant(scheme) -> None:
    """At a knot the planned torque; between knots the scheme's weights (linear, or quadratic
    through the midpoint)."""
    solution = synthetic_solution(ROBOT, 41, 2.0, scheme=scheme)
    samples = control_samples(solution, ROBOT, 40.0)  # samples at every knot (h = 50 ms) and between
    tau = samples["tau"].values
    np.testing.assert_allclose(tau[::2], solution.tau, rtol=0, atol=TOL)
    middle = 0.5 * (solution.tau[:-1] + solution.tau[1:])
    if scheme == "trapezoidal":
        np.testing.assert_allclose(tau[1::2], middle, rtol=0, atol=TOL)
    else:  # quadratic through the interval's ends and midpoint, at a quarter of the interval
        k, m, e = solution.tau[0:-2:2], solution.tau[1:-1:2], solution.tau[2::2]
        np.testing.assert_allclose(tau[1::4], 0.375 * k + 0.75 * m - 0.125 * e, rtol=0, atol=TOL)
    assert samples.header["tau"].startswith("planned")


def test_inverse_dynamics_torques_balance_the_contact_wrenches(centroidal) -> None:
    """Without planned torques: the joint rows of M a + h - sum J_c^T w_c (crba, nonlinear
    effects and the sole Jacobians, not rnea)."""
    samples = control_samples(centroidal, ROBOT, RATE)
    model, data = ROBOT.model, ROBOT.model.createData()
    q, v, a = (samples[key].values for key in ("q", "v", "a"))
    for k in range(0, len(samples.t), 5):
        M = pin.crba(model, data, q[k])
        M = np.triu(M) + np.triu(M, 1).T
        generalized = M @ a[k] + pin.nonLinearEffects(model, data, q[k], v[k])
        pin.computeJointJacobians(model, data, q[k])
        pin.framesForwardKinematics(model, data, q[k])
        for c in centroidal.contacts:
            J = pin.getFrameJacobian(model, data, model.getFrameId(ROBOT.contacts[c].frame), pin.LOCAL)
            generalized -= J.T @ samples[f"wrench_sole.{c}"].values[k]
        np.testing.assert_allclose(samples["tau"].values[k], generalized[6:], rtol=0, atol=1e-8)
    assert samples.header["tau"].startswith("inverse dynamics")


def test_world_wrenches_cops_com_and_momentum(full) -> None:
    """World wrenches: the sole wrench with its axes turned; the CoP: on the sole plane, where
    the wrench has no tilting torque; CoM: mass-weighted link CoMs; momentum: the centroidal map
    times v, its rate Ag a + dAg v."""
    samples = control_samples(full, ROBOT, RATE)
    model, data = ROBOT.model, ROBOT.model.createData()
    q, v, a = (samples[key].values for key in ("q", "v", "a"))
    mass = sum(inertia.mass for inertia in model.inertias)
    on_ground = {c: 0 for c in full.contacts}
    for k in range(len(samples.t)):
        pin.forwardKinematics(model, data, q[k])
        pin.updateFramePlacements(model, data)
        com = sum(model.inertias[j].mass * data.oMi[j].act(model.inertias[j].lever)
                  for j in range(1, model.njoints)) / mass  # fmt: skip
        np.testing.assert_allclose(samples["com"].values[k], com, rtol=0, atol=TOL)
        Ag = pin.computeCentroidalMap(model, data, q[k])
        np.testing.assert_allclose(samples["momentum"].values[k], Ag @ v[k], rtol=0, atol=1e-8)
        dAg = pin.computeCentroidalMapTimeVariation(model, data, q[k], v[k])
        rate = Ag @ a[k] + dAg @ v[k]
        np.testing.assert_allclose(samples["momentum_rate"].values[k], rate, rtol=0, atol=1e-8)
        pin.forwardKinematics(model, data, q[k])
        pin.updateFramePlacements(model, data)
        for c in full.contacts:
            sole = data.oMf[model.getFrameId(ROBOT.contacts[c].frame)]
            w = samples[f"wrench_sole.{c}"].values[k]
            world = pin.SE3(sole.rotation, np.zeros(3)).act(pin.Force(w))
            np.testing.assert_allclose(samples[f"wrench_world.{c}"].values[k], world.vector, rtol=0, atol=TOL)
            cop = samples[f"cop.{c}"].values[k]
            if w[2] <= 0:
                assert np.isnan(cop).all()
                continue
            on_ground[c] += 1
            local = sole.actInv(cop)
            assert abs(local[2]) < TOL
            about_cop = pin.SE3(np.eye(3), local).actInv(pin.Force(w))  # the wrench taken at the CoP
            np.testing.assert_allclose(about_cop.angular[:2], 0.0, rtol=0, atol=1e-8)
    assert all(on_ground.values()) and on_ground["right_foot"] < len(samples.t)  # it lifts off
    contact = samples["contact"].values
    assert contact.dtype == bool and not contact[:, 1].all() and contact[:, 0].all()
    np.testing.assert_array_equal(contact[:, 1], full.active_at("right_foot", samples.t))


def test_names_and_units() -> None:
    samples = control_samples(synthetic_solution(ROBOT, 11, 1.0), ROBOT, RATE)
    joints = ROBOT.joint_names
    assert samples.header["joint_names"] == joints
    assert samples["q"].components[7:] == tuple(joints) and samples["tau"].components == tuple(joints)
    assert samples["q"].units[:7] == ("m",) * 3 + ("-",) * 4 and set(samples["q"].units[7:]) == {"rad"}
    assert samples["v"].units[:6] == ("m/s",) * 3 + ("rad/s",) * 3 and samples["a"].units[6] == "rad/s^2"
    assert set(samples["tau"].units) == {"N m"}
    assert samples["wrench_world.left_foot"].units == ("N",) * 3 + ("N m",) * 3
    assert samples["momentum"].units == ("kg m/s",) * 3 + ("kg m^2/s",) * 3
    columns = [column for column, _, _ in samples.flat()]
    assert len(columns) == len(set(columns)) and columns[0] == "time"


# ---------------------------------------------------------------- every format, read back
def test_csv_reads_back(written, full) -> None:
    with open(written["paths"]["csv"], newline="") as f:
        lines = f.read().splitlines()
    comments = [line for line in lines if line.startswith("#")]
    assert json.loads(comments[0].split(": ", 1)[1])["joint_names"] == ROBOT.joint_names
    units = comments[-1].removeprefix("# units: ").split(",")
    rows = list(csv.reader(lines[len(comments):]))
    header, body = rows[0], rows[1:]
    assert len(units) == len(header) and len(body) == len(written["samples"].t)
    assert dict(zip(header, units, strict=True)) == {c: u for c, u, _ in written["samples"].flat()}
    parse = {"true": 1.0, "false": 0.0}
    got = {column: np.array([parse.get(row[i], None) if row[i] in parse else float(row[i]) for row in body])
           for i, column in enumerate(header)}  # fmt: skip
    assert_columns(got, written["samples"], full)


def test_parquet_reads_back(written, full) -> None:
    import pyarrow.parquet as pq

    table = pq.read_table(written["paths"]["parquet"])
    header = json.loads(table.schema.metadata[b"cwc_planner"])
    assert header["joint_names"] == ROBOT.joint_names and header["rate"] == RATE
    for column, unit, _ in written["samples"].flat():
        field = table.schema.field(column)
        assert field.metadata[b"unit"].decode() == unit
        assert str(field.type) == ("bool" if column.startswith("contact.") else "double")
    columns = {name: table.column(name).to_numpy() for name in table.column_names}
    assert_columns(columns, written["samples"], full)


def test_json_reads_back(written, full) -> None:
    document = json.loads(Path(written["paths"]["json"]).read_text())
    assert document["format"] == "cwc-planner-trajectory"
    assert document["header"]["joint_names"] == ROBOT.joint_names
    got = {"time": np.array(document["time"])}
    for quantity in written["samples"].quantities:
        record = document["quantities"]
        for part in quantity.key:
            record = record[part]
        assert record["components"] == list(quantity.components) and record["units"] == list(quantity.units)
        values = np.array([[math.nan if x is None else x for x in row] for row in record["values"]], float)
        got.update(zip(quantity.columns(), values.T, strict=True))
    assert_columns(got, written["samples"], full)


def check_layout(value, kind: str) -> None:
    """``value`` has exactly the fields of the message ``kind`` (:data:`MESSAGES`), each of its type."""
    if kind.endswith("[]"):
        assert isinstance(value, list), kind
        for item in value:
            check_layout(item, kind[:-2])
    elif kind in MESSAGES:
        assert isinstance(value, dict) and set(value) == set(MESSAGES[kind]), (kind, value.keys())
        for name, sub in MESSAGES[kind].items():
            check_layout(value[name], sub)
    elif kind == "string":
        assert isinstance(value, str)
    elif kind == "float64":
        assert isinstance(value, float) and math.isfinite(value)
    else:
        bits = {"int32": (-(2**31), 2**31), "uint32": (0, 2**32)}[kind]
        assert isinstance(value, int) and not isinstance(value, bool) and bits[0] <= value < bits[1]


@pytest.mark.parametrize("kind", ["json", "yaml"])
def test_the_joint_trajectory_has_the_messages_layout(written, full, kind) -> None:
    path = written["paths"]["joint_trajectory" if kind == "json" else "yaml"]
    if kind == "json":
        msg = json.loads(Path(path).read_text())
    else:
        msg = yaml.safe_load(Path(path).read_text())
    check_layout(msg, "trajectory_msgs/JointTrajectory")
    joints = msg["joint_names"]
    assert joints == ROBOT.joint_names
    reference = written["reference"]
    for k, point in enumerate(msg["points"]):
        for key in ("positions", "velocities", "accelerations", "effort"):
            assert len(point[key]) == len(joints)
        stamp = point["time_from_start"]
        assert stamp["nanosec"] < 10**9
        assert abs(stamp["sec"] + stamp["nanosec"] * 1e-9 - written["samples"].t[k]) <= 1e-9
        np.testing.assert_allclose(point["positions"], reference["q"][k, 7:], rtol=0, atol=TOL)
        np.testing.assert_allclose(point["velocities"], reference["v"][k, 6:], rtol=0, atol=TOL)
        np.testing.assert_allclose(point["accelerations"], reference["a"][k, 6:], rtol=0, atol=TOL)
        np.testing.assert_allclose(point["effort"], reference["tau"][k], rtol=0, atol=TOL)
    assert len(msg["points"]) == len(written["samples"].t)


def test_yaml_floats_read_as_floats_in_yaml_1_1() -> None:
    for x in (1e-05, -2.5e-12, 3e20, 0.1, 1.0, -0.0, 123456789.0):
        assert yaml.safe_load(yaml_float(x)) == x and isinstance(yaml.safe_load(yaml_float(x)), float)


def mcap_messages(path: Path) -> dict[str, list]:
    """``{topic: [(log_time, decoded message)]}``: protobuf messages decoded with the file's own
    schemas, JSON ones parsed."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    from mcap.reader import make_reader

    classes, out = {}, {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            if schema.encoding == "protobuf":
                if schema.id not in classes:
                    pool = descriptor_pool.DescriptorPool()
                    for file in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
                        pool.Add(file)
                    descriptor = pool.FindMessageTypeByName(schema.name)
                    classes[schema.id] = message_factory.GetMessageClass(descriptor)
                decoded = classes[schema.id].FromString(message.data)
            else:
                assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
                decoded = json.loads(message.data)
            out.setdefault(channel.topic, []).append((message.log_time, schema.name, decoded))
    return out


def test_mcap_reads_back(written, full) -> None:
    from mcap.reader import make_reader

    path, samples, reference = written["paths"]["mcap"], written["samples"], written["reference"]
    topics = mcap_messages(path)
    n = len(samples.t)
    assert {topic: len(messages) for topic, messages in topics.items()} == {
        "/robot": 1, "/tf": n, "/joint_states": n, "/contacts": n, "/trajectory": n}  # fmt: skip
    with open(path, "rb") as f:
        metadata = {record.name: record.metadata for record in make_reader(f).iter_metadata()}
    assert json.loads(metadata["cwc_planner"]["joint_names"]) == ROBOT.joint_names
    # /trajectory: every quantity
    got: dict[str, list] = {}
    for log_time, schema, row in topics["/trajectory"]:
        assert schema == "cwc_planner.Trajectory"
        got.setdefault("time", []).append(row["time"])
        assert abs(log_time * 1e-9 - row["time"]) <= 1e-9
        for quantity in samples.quantities:
            record = row
            for part in quantity.key:
                record = record[part]
            for column, component in zip(quantity.columns(), quantity.components, strict=True):
                value = record[component]
                got.setdefault(column, []).append(math.nan if value is None else float(value))
    assert_columns({key: np.array(values) for key, values in got.items()}, samples, full)
    # /joint_states: foxglove.JointStates
    for k, (_, schema, msg) in enumerate(topics["/joint_states"]):
        assert schema == "foxglove.JointStates" and [j.name for j in msg.joints] == ROBOT.joint_names
        for field, want in (("position", reference["q"][k, 7:]), ("velocity", reference["v"][k, 6:]),
                            ("acceleration", reference["a"][k, 6:]), ("effort", reference["tau"][k])):
            np.testing.assert_allclose([getattr(j, field) for j in msg.joints], want, rtol=0, atol=TOL)
        assert msg.timestamp.seconds + msg.timestamp.nanos * 1e-9 == pytest.approx(samples.t[k], abs=1e-9)
    # /tf: foxglove.FrameTransforms, world -> every link, as pinocchio places them at Solution.sample's q
    model, data = ROBOT.model, ROBOT.model.createData()
    frames = link_frames(ROBOT)
    for k, (_, schema, msg) in enumerate(topics["/tf"]):
        assert schema == "foxglove.FrameTransforms"
        assert [t.child_frame_id for t in msg.transforms] == frames
        assert {t.parent_frame_id for t in msg.transforms} == {"world"}
        pin.framesForwardKinematics(model, data, reference["q"][k])
        for t in msg.transforms:
            placement = data.oMf[model.getFrameId(t.child_frame_id)]
            p, r = t.translation, t.rotation
            np.testing.assert_allclose([p.x, p.y, p.z], placement.translation, rtol=0, atol=TOL)
            rotation = pin.Quaternion(r.w, r.x, r.y, r.z).toRotationMatrix()
            np.testing.assert_allclose(rotation, placement.rotation, rtol=0, atol=1e-9)
    # /robot: every link with a visual, meshes embedded as the files' bytes
    (_, schema, scene), = topics["/robot"]
    assert schema == "foxglove.SceneUpdate"
    entities = {e.frame_id: e for e in scene.entities}
    drawn = visuals(ROBOT)
    assert set(entities) == {v.link for v in drawn} and all(e.frame_locked for e in entities.values())
    models = [m for e in scene.entities for m in e.models]
    meshes = [v for v in drawn if v.shape == "mesh"]
    assert len(models) == len(meshes) and {m.media_type for m in models} == {"model/stl"}
    assert sorted(len(m.data) for m in models) == sorted(v.mesh.stat().st_size for v in meshes)
    assert sum(len(e.cylinders) + len(e.cubes) for e in scene.entities) == len(drawn) - len(meshes)
    # /contacts: a force arrow where a contact carries load, the CoM sphere
    for k, (_, _, update) in enumerate(topics["/contacts"]):
        entities = {e.id: e for e in update.entities}
        for c in full.contacts:
            loaded = samples[f"wrench_sole.{c}"].values[k, 2] > 0
            assert len(entities[f"force/{c}"].arrows) == int(loaded)
        p = entities["com"].spheres[0].pose.position
        np.testing.assert_allclose([p.x, p.y, p.z], samples["com"].values[k], rtol=0, atol=TOL)


def test_rerun_recording_reads_back(written, full) -> None:
    """Rerun's reader: the series (float64) to 1e-9, the link transforms (float32 in Rerun's
    format) to float32 precision, a static geometry under every link that has one."""
    from rerun.chunk import RrdReader

    samples, reference = written["samples"], written["reference"]
    reader = RrdReader(written["paths"]["rrd"])
    assert [store.application_id for store in reader.recordings()] == ["cwc-planner"]
    chunks: dict[str, list] = {}
    for chunk in reader.store().stream():
        chunks.setdefault(chunk.entity_path, []).append(chunk.to_record_batch().to_pydict())

    def timed(entity: str, component: str) -> tuple[np.ndarray, list]:
        rows = [(t, value) for batch in chunks[entity] if "time" in batch
                for t, value in zip(batch["time"], batch[component], strict=True)]  # fmt: skip
        rows.sort(key=lambda row: row[0])
        return np.array([t.total_seconds() for t, _ in rows]), [value for _, value in rows]

    got = {}
    for quantity in samples.quantities:
        entity = "/" + "/".join(("series", *quantity.key))
        times, values = timed(entity, "Scalars:scalars")
        np.testing.assert_allclose(times, samples.t, rtol=0, atol=1e-6)  # timedelta: microseconds
        names = [batch["SeriesLines:names"] for batch in chunks[entity] if "SeriesLines:names" in batch]
        assert names[0][0] == [f"{c} [{u}]" for c, u in zip(quantity.components, quantity.units, strict=True)]
        got.update(zip(quantity.columns(), np.array(values, float).T, strict=True))
    got["time"] = samples.t
    assert_columns(got, samples, full)
    model, data = ROBOT.model, ROBOT.model.createData()
    frames = link_frames(ROBOT)
    for name in frames:
        _, translations = timed(f"/robot/{name}", "Transform3D:translation")
        for k in (0, len(samples.t) // 2, len(samples.t) - 1):
            pin.framesForwardKinematics(model, data, reference["q"][k])
            want = data.oMf[model.getFrameId(name)].translation
            np.testing.assert_allclose(translations[k][0], want, rtol=0, atol=1e-6)
    static = [path for path, batches in chunks.items() if any("Asset3D:blob" in b for b in batches)]
    meshes = [v for v in visuals(ROBOT) if v.shape == "mesh"]
    assert len(static) == len(meshes)
    assert any("Cylinders3D:lengths" in b for batches in chunks.values() for b in batches)


# ---------------------------------------------------------------- command line, files
@pytest.fixture(scope="module")
def solved(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("solve") / "sway.npz"
    code, _, err = run(["solve", "talos_sway", "-p", "knots=3", "-q", "--out", str(path)])
    assert code == 0, err
    return path


def test_the_command_writes_beside_the_result(solved) -> None:
    solution = Solution.load(solved)
    for name in ("csv", "joint_trajectory"):
        code, out, err = run(["export", str(solved), "--format", name, "--rate", "50"])
        assert code == 0, err
        path = default_path(solved, name)
        assert out.startswith(f"wrote {path}: {name}, 121 samples at 50 Hz") and path.is_file()
    msg = json.loads(default_path(solved, "joint_trajectory").read_text())
    times = sample_times(solution.t[0], solution.t[-1], 50.0)
    sampled = solution.sample(times, ROBOT.model)
    positions = np.array([point["positions"] for point in msg["points"]])
    np.testing.assert_allclose(positions, sampled["q"][:, 7:], rtol=0, atol=TOL)
    assert "inverse dynamics" in out  # talos_sway plans centroidal dynamics


def test_the_help_lists_every_format() -> None:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit):
        main(["export", "--help"])
    text = " ".join(out.getvalue().split())
    for name, fmt in FORMATS.items():
        extra = f", extra {fmt.extra}" if fmt.extra else ""
        assert f"{name} {' '.join(fmt.holds.split())} [{fmt.suffix}{extra}]" in text
    assert {fmt.extra for fmt in FORMATS.values()} == {None, "export"}


@pytest.mark.parametrize("argv", [["--rate", "0"], ["--format", "xlsx"], ["--rate", "fast"]])
def test_bad_options_exit_2_before_loading(tmp_path, argv) -> None:
    with pytest.raises(SystemExit) as exit_:
        run(["export", str(tmp_path / "missing.npz"), *argv])
    assert exit_.value.code == 2


def test_a_missing_result_and_an_unwritable_out_are_errors(tmp_path, solved) -> None:
    code, _, err = run(["export", str(tmp_path / "missing.npz")])
    assert code == 2 and "planner export: error:" in err and "missing.npz" in err
    blocker = tmp_path / "file"
    blocker.write_text("")
    code, _, err = run(["export", str(solved), "--out", str(blocker / "x.csv")])
    assert code == 2 and "--out" in err


def test_a_failed_write_leaves_no_file(full, tmp_path, monkeypatch) -> None:
    path = tmp_path / "x.parquet"
    path.write_bytes(b"before")
    import pyarrow.parquet as pq

    def broken(table, where, **kwargs):
        where.write(b"PAR1 half a file")
        raise OSError("disk full")

    monkeypatch.setattr(pq, "write_table", broken)
    with pytest.raises(OSError, match="disk full"):
        export(full, path, "parquet", RATE, ROBOT)
    assert path.read_bytes() == b"before" and sorted(p.name for p in tmp_path.iterdir()) == ["x.parquet"]


def test_atomic_path_replaces_only_on_success(tmp_path) -> None:
    target = tmp_path / "out.rrd"
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp != target
        tmp.write_text("new")
    assert target.read_text() == "new"
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("partial")
        raise RuntimeError
    assert target.read_text() == "new" and [p.name for p in tmp_path.iterdir()] == ["out.rrd"]
