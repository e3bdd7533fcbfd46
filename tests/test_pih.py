"""The peg-in-hole case study: perception, episodes, calibration and Monte Carlo checks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from collabassess.cases.pih import perception as pc
from collabassess.cases.pih.run import assess_pih, simulate_runs, throughput_interval
from collabassess.cases.pih.study import PUBLISHED, table_4_1, wilson_interval
from tests.conftest import run_cli


def test_global_detection_recovers_every_part() -> None:
    rng = np.random.default_rng(1)
    sensor = pc.DepthSensor(dropout_probability=0.0)
    errors = []
    for _ in range(150):
        scene = pc.random_scene(rng)
        found = pc.assign_to_regions(
            pc.global_detection(pc.capture_point_cloud(scene, sensor, rng), sensor.pose)
        )
        for part in scene:
            estimate = found[part.region]
            assert estimate is not None
            errors.append(np.hypot(estimate[0] - part.x, estimate[1] - part.y))
    errors = np.array(errors)
    assert np.median(errors) < 0.0025 and np.percentile(errors, 95) < 0.005


def test_a_missing_part_makes_global_detection_fail() -> None:
    rng = np.random.default_rng(2)
    sensor = pc.DepthSensor(dropout_probability=0.0)
    scene = [p for p in pc.random_scene(rng) if p.region != "peg_1"]
    found = pc.assign_to_regions(
        pc.global_detection(pc.capture_point_cloud(scene, sensor, rng), sensor.pose)
    )
    assert found["peg_1"] is None and found["hole_1"] is not None
    washed_out = pc.DepthSensor(dropout_probability=1.0)
    scene = pc.random_scene(rng)
    found = pc.assign_to_regions(
        pc.global_detection(pc.capture_point_cloud(scene, washed_out, rng), washed_out.pose)
    )
    assert all(v is None for v in found.values())


def test_outliers_are_removed_not_clustered() -> None:
    rng = np.random.default_rng(3)
    sensor = pc.DepthSensor(dropout_probability=0.0, outlier_fraction=0.2)
    scene = pc.random_scene(rng)
    centroids = pc.global_detection(pc.capture_point_cloud(scene, sensor, rng), sensor.pose)
    assert len(centroids) == 4


def _reference_global_detection(
    cloud: np.ndarray, pose: np.ndarray, params: pc.GlobalDetection
) -> np.ndarray:
    """Algorithm 1 from a full distance matrix: no tree, no pair list, one episode."""
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial.distance import cdist

    world = cloud @ pose[:3, :3].T + pose[:3, 3]
    inside = np.all((world >= params.workspace_min) & (world <= params.workspace_max), axis=1)
    points = world[inside]
    distance = cdist(points, points)
    neighbours = (distance <= params.outlier_radius).sum(axis=1) - 1  # not itself
    points = points[neighbours >= params.outlier_min_neighbours]
    linked = cdist(points, points) <= params.cluster_tolerance
    count, labels = connected_components(linked, directed=False)
    centroids = [points[labels == k].mean(axis=0) for k in range(count)]
    sizes = np.bincount(labels, minlength=count)
    ok = (sizes >= params.cluster_min_points) & (sizes <= params.cluster_max_points)
    return np.array([c for c, keep in zip(centroids, ok, strict=True) if keep]).reshape(-1, 3)


def _by_x(centroids: np.ndarray) -> np.ndarray:
    return centroids[np.argsort(centroids[:, 0])]


def test_batched_global_detection_equals_a_dense_one_episode_reference() -> None:
    # Outliers and washed-out parts on, so removal and small clusters are exercised.
    rng = np.random.default_rng(11)
    sensor = pc.DepthSensor(outlier_fraction=0.05, dropout_probability=0.3)
    scenes = pc.random_scenes(rng, 12)
    cloud, episode = pc.capture_point_clouds(scenes, sensor, rng)
    batch = pc.global_detections(cloud, episode, len(scenes), sensor.pose)
    assert len(batch) == len(scenes)
    sizes = set()
    for e, found in enumerate(batch):
        reference = _reference_global_detection(
            cloud[episode == e], sensor.pose, pc.GlobalDetection()
        )
        sizes.add(len(reference))
        assert found.shape == reference.shape
        np.testing.assert_allclose(_by_x(found), _by_x(reference), rtol=0, atol=1e-12)
    assert len(sizes) > 1  # some episodes lost a part: the comparison covers both cases


def test_thresholded_rendering_has_the_distribution_of_thresholded_noise() -> None:
    from scipy.special import ndtr

    part = pc.PART_TYPES["hole"]
    count = 300
    for noise_sd in (0.4, 0.2):  # flips common (uniform draws) and rare (binomial counts)
        camera = pc.HandCamera(noise_sd=noise_sd)
        zeros = np.zeros(count)
        mask = pc.render_thresholded(
            [part] * count,
            zeros,
            zeros,
            zeros,
            pc.HandCamera(noise_sd=0.0),
            np.random.default_rng(0),
        )
        noisy = (
            pc.render_parts([part] * count, zeros, zeros, zeros, camera, np.random.default_rng(5))
            > camera.threshold
        )
        direct = pc.render_thresholded(
            [part] * count, zeros, zeros, zeros, camera, np.random.default_rng(6)
        )
        expected_dark = ndtr((camera.threshold - 1) / noise_sd)
        expected_bright = ndtr(-camera.threshold / noise_sd)
        for image in (noisy, direct):
            dark_on_part = 1 - image[mask].mean()
            bright_off_part = image[~mask].mean()
            for seen, p, n in (
                (dark_on_part, expected_dark, mask.sum()),
                (bright_off_part, expected_bright, (~mask).sum()),
            ):
                assert abs(seen - p) < 5 * np.sqrt(p * (1 - p) / n), (noise_sd, seen, p)


def test_blob_poses_against_a_per_image_covariance_reference() -> None:
    from scipy import ndimage

    rng = np.random.default_rng(8)
    camera = pc.HandCamera(noise_sd=0.35)  # ragged blobs and specks around them
    count = 40
    parts = [pc.PART_TYPES["peg" if k % 2 else "hole"] for k in range(count)]
    binary = pc.render_thresholded(
        parts,
        rng.uniform(-0.01, 0.01, count),
        rng.uniform(-0.01, 0.01, count),
        rng.uniform(-np.pi / 2, np.pi / 2, count),
        camera,
        rng,
    )
    binary[3] = False  # an empty image: no blob, no pose
    results = pc.blob_poses(binary, camera)
    n = camera.pixels
    for image, result in zip(binary, results, strict=True):
        labels, blobs = ndimage.label(image)
        if blobs == 0:
            assert result.offset is None
            continue
        sizes = np.bincount(labels.ravel())[1:]
        rows, cols = np.nonzero(labels == 1 + int(np.argmax(sizes)))
        xy = np.stack([cols, rows], axis=1) * camera.metres_per_pixel
        xy -= (n - 1) / 2 * camera.metres_per_pixel
        covariance = np.cov(xy.T, bias=True)
        values, vectors = np.linalg.eigh(covariance)
        major = vectors[:, np.argmax(values)]
        angle = (np.arctan2(major[1], major[0]) + np.pi / 2) % np.pi - np.pi / 2
        assert result.offset is not None
        dx, dy, theta = result.offset
        np.testing.assert_allclose([dx, dy], xy.mean(axis=0), rtol=0, atol=1e-12)
        assert abs((theta - angle + np.pi / 2) % np.pi - np.pi / 2) < 1e-8
        assert pc.blob_poses(image[None], camera)[0] == result  # the batch of one agrees


@pytest.mark.parametrize("degrees", [-80, -45, -10, 0, 15, 30, 60, 85])
def test_pca_angle_and_offset_of_rectangles(degrees: float) -> None:
    camera = pc.HandCamera(noise_sd=0.0)
    rng = np.random.default_rng(4)
    angle = np.radians(degrees)
    image = pc.render_part(pc.PART_TYPES["hole"], 0.004, -0.003, angle, camera, rng)
    dx, dy, theta = pc.local_detection(image, camera)
    assert abs((theta - angle + np.pi / 2) % np.pi - np.pi / 2) < np.radians(2)
    assert abs(dx - 0.004) < 0.0005 and abs(dy + 0.003) < 0.0005


def test_pose_composition_eq_4_1() -> None:
    x, y, yaw = pc.object_pose((0.3, 0.1, np.pi / 2), (0.01, 0.0, 0.2))
    assert (x, y, yaw) == pytest.approx((0.3, 0.11, np.pi / 2 + 0.2))


def test_table_4_1_order() -> None:
    experiments = table_4_1()
    assert len(experiments) == 24
    assert (experiments[0].SA, experiments[0].SB, experiments[0].SC) == (True, True, True)
    assert (experiments[7].SA, experiments[7].SB, experiments[7].SC) == (False, False, False)
    assert experiments[11].task == "T2" and experiments[11].SA and not experiments[11].SB
    assert experiments[16].configuration == "RS" and experiments[16].SB and experiments[16].SC


def test_wilson_interval_of_published_74_percent() -> None:
    low, high = wilson_interval(37, 50)
    assert (round(100 * low, 1), round(100 * high, 1)) == (60.4, 84.1)


def test_throughput_interval_against_a_bootstrap() -> None:
    rng = np.random.default_rng(5)
    good = (rng.random(4000) < 0.9).astype(int)
    elapsed = rng.gamma(20, 1.5, 4000)
    _rate, low, high = throughput_interval(good.tolist(), elapsed.tolist())
    boot = []
    for _ in range(400):
        pick = rng.integers(0, 4000, 4000)
        boot.append(good[pick].sum() / elapsed[pick].sum())
    assert np.std(boot) == pytest.approx((high - low) / (2 * 1.96), rel=0.15)


@pytest.mark.slow  # three simulations, one in two processes
def test_jobs_and_seed_reproducibility() -> None:
    one = simulate_runs(7, 3, jobs=1)
    assert one == simulate_runs(7, 3, jobs=2)
    assert one != simulate_runs(8, 3, jobs=1)


def test_default_run_end_to_end(tmp_path: Path) -> None:
    out = tmp_path / "pih"
    result = run_cli("simulate", "pih", "--out", str(out), "--no-plots", "-q", timeout=300)
    assert result.returncode == 0, result.stderr
    for name in ("runs.csv", "results.csv", "subplan_times.csv", "results.json", "report.md"):
        assert (out / name).exists(), name
    doc = json.loads((out / "results.json").read_text())
    assert {
        "seed",
        "replicates",
        "experiments",
        "anova",
        "ttests",
        "whatif",
        "dominance",
        "monte_carlo",
    } <= set(doc)
    assert set(doc["experiments"][0]) >= {
        "id",
        "configuration",
        "task",
        "SA",
        "SB",
        "SC",
        "total_time",
        "success",
        "apr",
        "apr_ci",
    }
    assert set(doc["anova"]) == {"T1", "T2"} and set(doc["dominance"]) == {"T1", "T2"}
    assert {"apr_base", "breakeven_delta_t", "curve"} <= set(doc["whatif"])
    assert "simulated" in (out / "report.md").read_text().lower()
    # The thesis's conclusions hold at its 50 replicates.
    c = doc["conclusions"]
    assert c["rd_best_beats_rs_best"] == {"T1": True, "T2": True}
    assert c["sc_lowers_mean_apr"] and c["sa_helps_more_on_t2"] and c["sb_below_5_percent"]
    again = run_cli("simulate", "pih", "--out", str(out), "--no-plots", "-q", timeout=300)
    assert again.returncode == 2 and "--force" in again.stderr


@pytest.mark.slow  # two full peg-in-hole simulations: 1.5 min
def test_same_seed_gives_byte_identical_files(tmp_path: Path) -> None:
    folders = []
    for name in ("a", "b"):
        out = tmp_path / name
        result = run_cli(
            "simulate", "pih", "--replicates", "4", "--out", str(out), "-q", timeout=300
        )
        assert result.returncode == 0, result.stderr
        folders.append(out)
    files = sorted(p.relative_to(folders[0]) for p in folders[0].rglob("*") if p.is_file())
    assert len(files) > 10
    for rel in files:
        a, b = (folders[0] / rel).read_bytes(), (folders[1] / rel).read_bytes()
        if rel.suffix in {".md", ".json"}:
            a, b = (
                a.replace(str(folders[0]).encode(), b""),
                b.replace(str(folders[1]).encode(), b""),
            )
        assert a == b, rel


@pytest.mark.slow
def test_calibration_against_tables_4_2_and_4_3(tmp_path: Path) -> None:
    """With 2000 replicates: every Πr inside the Wilson interval of the thesis's 50-replicate
    value; APR within 10 % for at least 20 of 24 and within 15 % for all; Monte Carlo
    throughput and CTMC APR agree."""
    runs = simulate_runs(11, 2000, jobs=2)
    path = tmp_path / "runs.csv"
    path.write_text(runs)
    _, outcome = assess_pih(path, runs, 11, 2000)
    experiments = outcome.results["experiments"]
    errors = []
    for e in experiments:
        _total, success, apr = PUBLISHED[e["id"]]
        low, high = wilson_interval(success / 100 * 50, 50)
        assert low <= e["success"] <= high, e["id"]
        errors.append(abs(e["apr"] - apr) / apr)
    assert sum(err <= 0.10 for err in errors) >= 20
    assert max(errors) <= 0.15
    mc = outcome.results["monte_carlo"]
    assert sum(m["agrees"] for m in mc) >= 21
    for m in mc:
        half = (m["ci_high"] - m["ci_low"]) / 2
        assert abs(m["apr_mc"] - m["apr_ctmc"]) <= 2 * half
