"""The fit reads the SUMO runner's decisions.csv and /chicken_game_info .mcap recordings."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from mcap_ros2.writer import Writer

from chicken_traffic.errors import ChickenInputError
from chicken_traffic.experiment import collect_rows, simulate
from chicken_traffic.fit import GAME_INFO_TOPIC, fit_observations, observations_from_columns, read_game_info_columns, read_observations
from pod_recordings import record_pod_run

GAME_INFO_MSG = Path(__file__).resolve().parents[1] / "vehicle_io" / "msg" / "GameInfo.msg"
SUMO_COLUMNS = ["time_s", "interaction_id", "vehicle_id", "pedestrian_id", "vehicle_distance_m", "pedestrian_distance_m",
                "vehicle_boxes", "pedestrian_boxes", "interesting", "vehicle_yield_prob", "pedestrian_yield_prob",
                "vehicle_action", "pedestrian_action"]
# The dependencies of GameInfo, appended the way ros2 bags store a message definition.
DEPENDENCIES = {
    "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec\n",
    "geometry_msgs/Pose": "Point position\nQuaternion orientation\n",
    "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
}


@pytest.fixture(scope="module")
def played():
    """A simulated experiment (pedestrians' penalty 10 s), its decision rows as columns."""
    return collect_rows(list(simulate({"u_crash": 10.0, "subjects": 27, "crossings": 20, "seed": 3, "speed_noise": 0.0})))


def write_sumo_decisions(rows, path):
    """The rows in the SUMO runner's decisions.csv format: one interaction per crossing."""
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(SUMO_COLUMNS)
        for i in range(len(rows["time_s"])):
            subject, crossing = rows["subject"][i], rows["crossing"][i]
            writer.writerow([
                rows["time_s"][i] + 1000.0 * crossing, f"ped{subject}_x{crossing}", "pod", f"ped{subject}",
                rows["vehicle_distance_m"][i] if rows["vehicle_distance_m"][i] > 0 else "", rows["pedestrian_distance_m"][i],
                rows["vehicle_boxes"][i], rows["pedestrian_boxes"][i], int(rows["interesting"][i]),
                rows["vehicle_yield_prob"][i], rows["pedestrian_yield_prob"][i], rows["vehicle_action"][i], rows["pedestrian_action"][i],
            ])


def test_sumo_decisions_map_pedestrians_to_subjects_and_interactions_to_crossings(played, tmp_path):
    path = tmp_path / "decisions.csv"
    write_sumo_decisions(played, path)
    observations = read_observations(path)
    assert set(observations.subject) == {f"ped{s}" for s in range(27)}
    assert len(set(observations.crossing)) == 27 * 20
    direct_result, direct_counts = fit_observations(observations_from_columns(played))
    sumo_result, sumo_counts = fit_observations(observations)
    assert sumo_counts == direct_counts
    assert sumo_result.u_crash_mle == pytest.approx(direct_result.u_crash_mle)
    assert sumo_result.contains(10.0)


def game_info_message(time_s, played, vehicle_boxes, pedestrian_boxes, pedestrian_xy):
    pose = lambda x, y: {"position": {"x": float(x), "y": float(y), "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}  # noqa: E731
    return {
        "header": {"stamp": {"sec": int(time_s), "nanosec": int(round((time_s % 1) * 1e9))}, "frame_id": "map"},
        "game_played": bool(played), "yielding": False,
        "player1discrete": int(vehicle_boxes), "player2discrete": int(pedestrian_boxes),
        "player1yieldprob": 0.5, "player2yieldprob": 0.5,
        "player1_pose": pose(0.0, 1.0), "player2_pose": pose(*pedestrian_xy),
    }


def write_recording(rows, subject, path, start_s=1_700_000_000.0):
    """One subject's crossings as a ros2 .mcap of GameInfo; crossings 60 s apart, walking along -y.

    Vehicle boxes are -1 once it has passed (no conflict), as the project's ROS node writes them."""
    definition = GAME_INFO_MSG.read_text() + "".join(f"{'=' * 80}\nMSG: {name}\n{text}" for name, text in DEPENDENCIES.items())
    mine = np.flatnonzero(rows["subject"] == subject)
    with path.open("wb") as handle:
        writer = Writer(handle)
        schema = writer.register_msgdef("pod2_msgs/msg/GameInfo", definition)
        for i in mine:
            time_s = start_s + 60.0 * rows["crossing"][i] + rows["time_s"][i]
            message = game_info_message(time_s, rows["interesting"][i], rows["vehicle_boxes"][i], rows["pedestrian_boxes"][i],
                                        (2.0, -rows["pedestrian_distance_m"][i]))
            writer.write_message(GAME_INFO_TOPIC, schema, message, log_time=int(time_s * 1e9))
        writer.finish()
    return mine


def test_game_info_recording_reads_back_with_crossings_and_inferred_actions(played, tmp_path):
    path = tmp_path / "subject7.mcap"
    mine = write_recording(played, 7, path)
    columns = read_game_info_columns(path)
    assert columns["subject"] == ["subject7"] * len(mine)
    assert columns["crossing"] == list(played["crossing"][mine])
    assert columns["pedestrian_boxes"] == list(played["pedestrian_boxes"][mine])
    assert columns["interesting"] == list(played["interesting"][mine])
    observations = observations_from_columns(columns)
    # speed_noise 0: walking at FAST except while accelerating over the first 2 m (from half speed)
    truth = played["pedestrian_action"][mine] == "SLOW"
    after_warm_up = observations.action_known & (played["pedestrian_distance_m"][mine] < 5.0)
    assert after_warm_up.sum() > 100 and truth[after_warm_up].any()
    assert np.array_equal(observations.slow[after_warm_up], truth[after_warm_up])


def test_fit_reads_one_recording_per_subject_and_recovers_the_penalty(played, tmp_path):
    paths = [tmp_path / f"subject{s}.mcap" for s in range(27)]
    for subject, path in enumerate(paths):
        write_recording(played, subject, path)
    result, counts = fit_observations(read_observations(paths))
    assert counts["recorded"] == len(played["time_s"])
    assert counts["action_unknown"] == 0  # the last row of a crossing is never interesting here
    assert result.status == "fitted" and result.contains(10.0)


def test_a_file_that_is_not_a_recording_is_reported(tmp_path):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file at all")
    with pytest.raises(ChickenInputError, match="not a readable mcap recording"):
        read_observations(bad)


def test_another_message_type_on_the_topic_is_reported(tmp_path):
    path = tmp_path / "strings.mcap"
    with path.open("wb") as handle:
        writer = Writer(handle)
        schema = writer.register_msgdef("std_msgs/msg/String", "string data\n")
        writer.write_message(GAME_INFO_TOPIC, schema, {"data": "hello"}, log_time=1)
        writer.finish()
    with pytest.raises(ChickenInputError, match="not pod2_msgs/msg/GameInfo"):
        read_observations(path)


def test_a_recording_without_game_info_is_reported(tmp_path):
    path = tmp_path / "other.mcap"
    with path.open("wb") as handle:
        writer = Writer(handle)
        schema = writer.register_msgdef("std_msgs/msg/String", "string data\n")
        writer.write_message("/chatter", schema, {"data": "hello"}, log_time=1)
        writer.finish()
    with pytest.raises(ChickenInputError, match=f"no {GAME_INFO_TOPIC} messages"):
        read_observations(path)


def test_a_file_that_is_not_parquet_is_reported(tmp_path):
    bad = tmp_path / "bad.parquet"
    bad.write_bytes(b"PAR? no")
    with pytest.raises(ChickenInputError, match="not a readable Parquet file"):
        read_observations(bad)


def test_reads_recordings_written_by_the_ros_node_recorder(played, tmp_path):
    """The node's recorder (cyclonedds CDR bytes, rosbags-generated schema) reads back the same."""
    from vehicle_io.messages import GameInfo, Header, Point, Pose, stamp
    from vehicle_io.recording import McapRecorder

    mine = np.flatnonzero(played["subject"] == 4)
    path = tmp_path / "node.mcap"
    recorder = McapRecorder(path, {"test": True})
    start_ns = 1_700_000_000 * 10**9
    for i in mine:
        time_ns = start_ns + int(round((60.0 * played["crossing"][i] + played["time_s"][i]) * 1e9))
        walking = played["pedestrian_distance_m"][i]
        recorder.write(GAME_INFO_TOPIC, GameInfo(
            header=Header(stamp(time_ns), "map"), game_played=bool(played["interesting"][i]),
            player1discrete=int(played["vehicle_boxes"][i]), player2discrete=int(played["pedestrian_boxes"][i]),
            player2_pose=Pose(position=Point(2.0, -walking, 0.0))), time_ns)
    recorder.write("/other_topic", GameInfo(), start_ns)
    recorder.close(True)
    columns = read_game_info_columns(path)
    assert columns["crossing"] == list(played["crossing"][mine])
    assert columns["pedestrian_boxes"] == list(played["pedestrian_boxes"][mine])
    assert columns["vehicle_boxes"] == list(played["vehicle_boxes"][mine])
    assert np.allclose(columns["time_s"], 1_700_000_000 + 60.0 * played["crossing"][mine] + played["time_s"][mine])
    assert np.allclose(columns["pedestrian_y"], -played["pedestrian_distance_m"][mine])


def test_no_conflict_rows_and_missing_poses_do_not_split_or_mislead_a_crossing(tmp_path):
    definition = GAME_INFO_MSG.read_text() + "".join(f"{'=' * 80}\nMSG: {name}\n{text}" for name, text in DEPENDENCIES.items())
    path = tmp_path / "gaps.mcap"
    boxes = [30, 29, 28, -1, -1, 26, 25, 24, -1, 0, 31, 30]  # lost the conflict twice, then a new crossing at 31
    with path.open("wb") as handle:
        writer = Writer(handle)
        schema = writer.register_msgdef("pod2_msgs/msg/GameInfo", definition)
        for i, n in enumerate(boxes):
            xy = (0.0, 0.0) if n < 0 else (1.0, 0.2 * n)
            writer.write_message(GAME_INFO_TOPIC, schema, game_info_message(10.0 + 0.5 * i, n >= 0, n, n, xy), log_time=1)
        writer.finish()
    columns = read_game_info_columns(path)
    assert columns["crossing"] == [0] * 10 + [1, 1]
    assert np.isnan(columns["pedestrian_x"][3]) and columns["pedestrian_x"][2] == 1.0


def test_fits_the_decisions_of_the_sumo_openpodcar_scenario(openpodcar_chicken_run, tmp_path):
    """The SUMO runner's real decisions.csv (libsumo, the paper's layout, ``chicken-traffic simulate``'s: see
    conftest.py) goes through the fit."""
    from chicken_traffic.cli import main

    # 120 trials: enough interesting states for the fit to see the pedestrians' configured 3 s (its 95% interval
    # is about 1.8 to 4.3 s here; 2.9 to 6.5 s at 240 trials)
    out = openpodcar_chicken_run
    with (out / "decisions.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    observations = read_observations(out / "decisions.csv")
    assert len(observations) == len(rows)
    assert observations.interesting.sum() == sum(r["interesting"] == "1" and int(r["pedestrian_boxes"]) >= 0 for r in rows)
    assert set(observations.crossing) == {r["interaction_id"] for r in rows}
    assert main(["fit", str(out / "decisions.csv"), "--out", str(tmp_path / "fit"), "--no-plots"]) == 0
    report = json.loads((tmp_path / "fit" / "report.json").read_text())
    assert report["filter_counts"]["recorded"] == len(rows) and report["n_observations"] > 0
    # the pedestrians play their own 3 s game (beliefs "own"): the fit finds it back
    low, high = report["u_crash_ci95"]
    assert report["status"] == "fitted" and low < 3.0 < high


def test_crossings_of_different_files_stay_apart(played, tmp_path):
    """Two SUMO runs number their interactions and pedestrians alike; their crossings must not merge."""
    first, second = tmp_path / "a" / "decisions.csv", tmp_path / "b" / "decisions.csv"
    for path in (first, second):
        path.parent.mkdir()
        write_sumo_decisions(played, path)
    one = fit_observations(read_observations(first))[1]
    both = fit_observations(read_observations([first, second]))[1]
    assert all(both[key] == 2 * one[key] for key in one)
    assert len(set(read_observations([first, second]).crossing)) == 2 * 27 * 20


# CSV bytes: encodings, byte-order marks, duplicated and unknown columns

def observation_csv(name: str = "José") -> str:
    """Three rows of one crossing with a known action each: what the fit reads, as text."""
    return ("subject,crossing,time_s,pedestrian_boxes,interesting,pedestrian_action\n"
            f"{name},1,0.0,12,true,SLOW\n{name},1,0.5,11,true,FAST\n{name},1,1.0,10,true,SLOW\n")


def read_back(path: Path):
    observations = read_observations(path)
    return observations.subject.tolist(), observations.pedestrian_boxes.tolist(), observations.slow.tolist()


@pytest.mark.parametrize("encoded", [
    lambda text: b"\xef\xbb\xbf" + text.encode("utf-8"),  # spreadsheets' UTF-8 with a byte-order mark
    lambda text: text.encode("utf-16"),  # this machine's order, after its mark
    lambda text: b"\xff\xfe" + text.encode("utf-16-le"),
    lambda text: b"\xfe\xff" + text.encode("utf-16-be"),
])
def test_a_byte_order_mark_is_read_as_the_encoding_it_marks(tmp_path, encoded):
    (tmp_path / "plain.csv").write_bytes(observation_csv().encode("utf-8"))
    (tmp_path / "marked.csv").write_bytes(encoded(observation_csv()))
    assert read_back(tmp_path / "marked.csv") == read_back(tmp_path / "plain.csv") == (["José"] * 3, [12, 11, 10], [True, False, True])


@pytest.mark.parametrize("mark", [b"", b"\xef\xbb\xbf"])
def test_latin1_bytes_are_one_error_naming_the_file_the_offset_and_utf8(tmp_path, mark):
    data = mark + observation_csv().encode("latin-1")
    (tmp_path / "latin.csv").write_bytes(data)
    offset = data.index(b"\xe9")  # the é of José
    with pytest.raises(ChickenInputError, match=rf"^{tmp_path / 'latin.csv'}: byte {offset} \(0xe9\) is not UTF-8; save the file as UTF-8"):
        read_observations(tmp_path / "latin.csv")


def test_utf16_without_its_mark_is_one_error_naming_the_nul_byte(tmp_path):
    (tmp_path / "u16.csv").write_bytes(observation_csv().encode("utf-16-le"))
    with pytest.raises(ChickenInputError, match=r"u16.csv: byte 1 is a NUL byte, as in UTF-16 without a byte-order mark"):
        read_observations(tmp_path / "u16.csv")


def test_a_column_named_twice_is_one_error_naming_it_and_both_fields(tmp_path):
    text = observation_csv().replace("pedestrian_action", "interesting", 1)
    (tmp_path / "twice.csv").write_text(text)
    with pytest.raises(ChickenInputError, match=r"twice.csv: column 'interesting' is in the header twice \(fields 5 and 6\)"):
        read_observations(tmp_path / "twice.csv")


def test_an_unknown_column_is_a_warning_with_the_close_known_name(tmp_path):
    from chicken_traffic.fit import UnknownColumnsWarning

    (tmp_path / "typo.csv").write_text(observation_csv().replace("pedestrian_action", "pedestrain_action").replace(",interesting,", ",intresting,"))
    with pytest.warns(UnknownColumnsWarning) as caught:
        with pytest.raises(ChickenInputError, match="^without an interesting column the data needs vehicle_distance_m or vehicle_boxes to compute it$"):
            read_observations(tmp_path / "typo.csv")
    (warning,) = caught
    assert warning.message.columns == ["intresting", "pedestrain_action"]
    assert str(warning.message).startswith(f"{tmp_path / 'typo.csv'}: unknown column(s) 'intresting' (did you mean interesting?), "
                                           "'pedestrain_action' (did you mean pedestrian_action?), ignored; the fit reads subject, ")


def test_columns_other_writers_of_this_package_add_are_not_unknown(tmp_path, played):
    """synth's observation files and the SUMO runner's decisions.csv carry columns the fit does not read."""
    import warnings

    from chicken_traffic.experiment import write_observations

    write_observations(played, tmp_path / "synth.csv")
    write_sumo_decisions(played, tmp_path / "decisions.csv")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        read_observations(tmp_path / "synth.csv")
        read_observations(tmp_path / "decisions.csv")


# -- recordings read in part (issue 13) -----------------------------------------------------------------------

def three_chunk_recording(path: Path) -> list:
    """900 GameInfo messages from the node's recorder (64 kB chunks: three of them), player1discrete = its index;
    returns the chunk indexes of the whole file, as mcap's own indexed reader finds them."""
    from mcap.reader import make_reader

    from vehicle_io.messages import GameInfo, Header, Point, Pose, stamp
    from vehicle_io.recording import McapRecorder

    recorder = McapRecorder(path, {"test": True})
    start_ns = 1_700_000_000 * 10**9
    for i in range(900):
        time_ns = start_ns + i * 10**8
        recorder.write(GAME_INFO_TOPIC, GameInfo(header=Header(stamp(time_ns), "map" * 60), game_played=True, player1discrete=i,
                                                 player2discrete=5, player2_pose=Pose(position=Point(2.0, -1.0, 0.0))), time_ns)
    recorder.close(True)
    with path.open("rb") as handle:
        chunks = sorted(make_reader(handle).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(chunks) >= 3
    return chunks


def indices_in(chunk) -> set[int]:
    """The messages a chunk holds, from its time range (message i is logged at start + 0.1 s i)."""
    start_ns = 1_700_000_000 * 10**9
    return set(range((chunk.message_start_time - start_ns) // 10**8, (chunk.message_end_time - start_ns) // 10**8 + 1))


def test_a_recording_cut_mid_chunk_reads_the_chunks_before_and_says_how_much_was_lost(tmp_path):
    """As a node killed with SIGKILL leaves it: no summary, the last chunk cut. Every message of the whole chunks before
    the cut is read; the warning names the bytes after the last whole record (100 of the file's)."""
    whole = tmp_path / "whole.mcap"
    chunks = three_chunk_recording(whole)
    cut = tmp_path / "killed.mcap"
    cut.write_bytes(whole.read_bytes()[: chunks[2].chunk_start_offset + 100])
    with pytest.warns(UserWarning, match=rf"read (\d+) {GAME_INFO_TOPIC} message\(s\); cut short or unreadable after byte "
                                         rf"{chunks[2].chunk_start_offset:,}: the last 100 of {chunks[2].chunk_start_offset + 100:,} bytes"):
        columns = read_game_info_columns(cut)
    assert columns["vehicle_boxes"] == sorted(indices_in(chunks[0]) | indices_in(chunks[1]))


def test_a_damaged_chunk_is_skipped_and_the_chunks_after_it_are_read(tmp_path):
    whole = tmp_path / "whole.mcap"
    chunks = three_chunk_recording(whole)
    data = bytearray(whole.read_bytes())
    middle = chunks[1].chunk_start_offset + chunks[1].chunk_length // 2
    data[middle: middle + 16] = bytes(16)  # zeros inside the second chunk's compressed bytes
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    with pytest.warns(UserWarning, match=rf"1 damaged chunk\(s\) of {chunks[1].compressed_size:,} bytes skipped"):
        columns = read_game_info_columns(damaged)
    assert columns["vehicle_boxes"] == sorted(set(range(900)) - indices_in(chunks[1]))


def test_fit_says_a_recording_was_cut_in_one_line(tmp_path, capsys):
    """On the command line the loss is one warning line, as an unknown column's is, not Python's two-line
    ``file:line: RecordingDamagedWarning`` form with the source line under it."""
    from chicken_traffic.cli import main

    whole = tmp_path / "whole.mcap"
    chunks = three_chunk_recording(whole)
    cut = tmp_path / "killed.mcap"
    cut.write_bytes(whole.read_bytes()[: chunks[2].chunk_start_offset + 100])
    main(["fit", str(cut), "--out", str(tmp_path / "out"), "--no-plots"])
    warned = [line for line in capsys.readouterr().err.splitlines() if "cut short" in line or "Warning" in line]
    assert len(warned) == 1 and warned[0].startswith(f"chicken-traffic fit: warning: {cut}: read ") and "the last 100 of" in warned[0]


def test_an_eight_byte_recording_is_one_error_naming_the_file(tmp_path, capsys):
    """Only MCAP's magic: the fit said "Invalid argument" (a seek before the start), naming no file."""
    from chicken_traffic.cli import main

    eight = tmp_path / "eight.mcap"
    eight.write_bytes(b"\x89MCAP0\r\n")
    assert main(["fit", str(eight), "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err == (f"chicken-traffic fit: error: {eight}: not a readable mcap recording of {GAME_INFO_TOPIC} "
                                       "(not an MCAP file, or cut short before its first record)\n")


def test_a_recording_of_the_pods_inputs_replays_and_fits(tmp_path):
    """Issue 14: a run on the pod's stack (yolov8 detections, their velocities, rtabmap odometry) recorded as the node
    records it: replay feeds those inputs back identically, and fit reads its /chicken_game_info, whose pedestrian
    positions are the detections' bbox3d centres."""
    from vehicle_io.replay import replay

    path = record_pod_run(tmp_path / "pod.mcap")

    report = replay(path)
    assert report.decisions == 30 and report.identical == 30, report.mismatches
    assert any(row["reason"] == "game" for row in report.rows)
    columns = read_game_info_columns(path)
    played = [i for i, interesting in enumerate(columns["interesting"]) if interesting]
    assert len(columns["time_s"]) == 30 and played
    assert all(columns["pedestrian_x"][i] == pytest.approx(0.6) for i in played)
    assert all(columns["pedestrian_y"][i] == pytest.approx(-1.2 + 0.4 * 0.1 * i) for i in played)
