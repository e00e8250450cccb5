"""Snapshot readers: the real files in shared/data, generated round trips, corrupt files."""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import astropy.units as u
import h5py
import numpy as np
import pytest

from lichtspiel.errors import LichtspielError, SnapshotError
from lichtspiel.snapshots import (
    GADGET_UNITS,
    Family,
    ReadOptions,
    Snapshot,
    detect_format,
    load_run,
    read_snapshot,
    read_snapshots,
    write_gadget,
    write_hdf5,
)
from lichtspiel.snapshots.numpy_io import write_npz
from lichtspiel.snapshots.text import write_text

DATA = Path(__file__).parents[2] / "shared" / "data"
GALAXY = DATA / "gadget" / "galaxy_littleendian.dat"
GAS_LE = DATA / "gadget" / "gassphere_littleendian.dat"
GAS_BE = DATA / "gadget" / "gassphere_bigendian.dat"
SWIFT = DATA / "hdf5" / "swift_glassCube_16.hdf5"
HALO = DATA / "hdf5" / "dm_halo.h5py"

needs_data = pytest.mark.skipif(not GALAXY.exists(), reason="shared/data is not checked out")


def same(a: Snapshot, b: Snapshot) -> None:
    assert np.array_equal(a.positions.value, b.positions.value)
    assert (a.velocities is None) == (b.velocities is None)
    if a.velocities is not None:
        assert np.array_equal(a.velocities.value, b.velocities.value)
    if a.masses is not None:
        assert np.array_equal(a.masses.value, b.masses.value)
    assert np.array_equal(a.ids, b.ids)
    assert np.array_equal(a.family, b.family)


def toy(n_per_type=(3, 4, 5, 0, 2, 1), seed=0) -> Snapshot:
    """A small snapshot with every kind of data: equal masses for some types,
    per-particle masses for others, gas with an extra column, a periodic box."""
    rng = np.random.default_rng(seed)
    fam = np.repeat(np.arange(6, dtype=np.uint8), n_per_type)
    n = len(fam)
    mass = np.where(fam == 1, 0.5, rng.uniform(1, 2, n))  # halo: one mass, others vary
    u_col = np.where(fam == 0, rng.uniform(0, 1, n), np.nan)
    return Snapshot(
        positions=rng.uniform(0, 10, (n, 3)) * u.kpc,
        velocities=rng.normal(size=(n, 3)) * u.km / u.s,
        masses=mass * GADGET_UNITS.mass,
        ids=rng.permutation(np.arange(10, 10 + n)).astype(np.uint64),
        family=fam,
        time=1.25 * GADGET_UNITS.time,
        units=GADGET_UNITS,
        box_size=[10.0] * 3 * u.kpc,
        periodic=True,
        columns={"InternalEnergy": u_col * (u.km / u.s) ** 2},
    )


# --------------------------------------------------------------------------- real files


@needs_data
def test_galaxy_gadget1_counts_masses_ids():
    s = read_snapshot(GALAXY)
    assert s.meta["format"] == "gadget1"
    assert s.meta["byte_order"] == "<"
    assert s.counts == (0, 40000, 20000, 0, 0, 0)
    assert len(s) == 60000
    halo, disk = s.family == Family.HALO, s.family == Family.DISK
    assert np.all(s.masses.value[halo] == s.masses.value[0])
    assert s.masses.value[0] == pytest.approx(0.0010463387, rel=1e-7)
    assert s.masses.value[disk][0] == pytest.approx(0.0002325197, rel=1e-7)
    assert s.masses.value[halo].sum() == pytest.approx(41.85, abs=0.01)
    assert s.masses.value[disk].sum() == pytest.approx(4.65, abs=0.01)
    assert np.array_equal(s.ids[halo], np.arange(1, 40001))
    assert np.array_equal(s.ids[disk], np.arange(40001, 60001))
    assert s.positions.unit == u.kpc
    assert s.positions.dtype == np.float32
    assert not s.periodic
    assert s.box_size is None


@needs_data
def test_galaxy_matches_raw_bytes_and_readme_facts():
    s = read_snapshot(GALAXY)
    # Independent of our reader: the README's payload offsets.
    raw_pos = np.fromfile(GALAXY, "<f4", count=180000, offset=268).reshape(-1, 3)
    raw_vel = np.fromfile(GALAXY, "<f4", count=180000, offset=720276).reshape(-1, 3)
    raw_ids = np.fromfile(GALAXY, "<u4", count=60000, offset=1440284)
    assert np.array_equal(s.positions.value, raw_pos)
    assert np.array_equal(s.velocities.value, raw_vel)
    assert np.array_equal(s.ids, raw_ids)
    first = np.isin(s.ids, np.r_[1:20001, 40001:50001])
    np.testing.assert_allclose(s.positions.value[first].mean(axis=0), [-94, -34, 0], atol=3)
    np.testing.assert_allclose(s.velocities.value[first].mean(axis=0), [69, 12.5, 0], atol=2)
    np.testing.assert_allclose(s.positions.value[~first].mean(axis=0), [94, 34, 0], atol=3)
    lo, hi = s.positions.value.min(axis=0), s.positions.value.max(axis=0)
    np.testing.assert_allclose(lo, [-191, -133, -99], atol=1.5)
    np.testing.assert_allclose(hi, [192, 132, 99], atol=1.5)


@needs_data
@pytest.mark.parametrize("path", [GAS_LE, GAS_BE])
def test_gassphere_both_byte_orders_nall_zero(path):
    s = read_snapshot(path)
    assert s.meta["byte_order"] == ("<" if path == GAS_LE else ">")
    assert s.meta["nall"] == [0] * 6  # the IC header leaves Nall 0: Npart is used
    assert s.counts == (1472, 0, 0, 0, 0, 0)
    assert np.all(s.masses.value == np.float32(6.7934784e-4))
    assert np.array_equal(s.ids, np.arange(1, 1473))
    assert np.all(s.velocities.value == 0)
    assert np.all(s.columns["InternalEnergy"].value == np.float32(0.05))
    assert s.columns["InternalEnergy"].unit == (u.km / u.s) ** 2
    assert np.abs(s.positions.value).max() == pytest.approx(0.927, abs=0.001)
    assert s.positions.dtype.isnative


@needs_data
def test_gassphere_big_and_little_endian_are_identical():
    same(read_snapshot(GAS_LE), read_snapshot(GAS_BE))


@needs_data
def test_swift_glass():
    s = read_snapshot(SWIFT)
    assert s.meta["format"] == "hdf5"
    assert s.counts == (4096, 0, 0, 0, 0, 0)
    assert s.positions.dtype == np.float64
    assert s.ids.dtype == np.uint64
    assert sorted(s.ids.tolist()) == list(range(1, 4097))
    np.testing.assert_allclose(s.masses.value, 1 / 4096, rtol=1e-6)
    assert s.periodic
    assert np.array_equal(s.box_size.value, [1, 1, 1])
    assert s.time.value == pytest.approx(366.707, abs=1e-3)
    assert s.units.length == u.cm  # SWIFT's Units group: all 1 = cgs
    rho = s.columns["Density"].value
    assert rho.min() > 0.985
    assert rho.max() < 1.005
    assert np.median(s.columns["SmoothingLength"].value) == pytest.approx(0.077, abs=0.002)
    assert {"Acceleration", "Entropy", "InternalEnergy", "Pressure"} <= set(s.columns)


@needs_data
def test_headerless_hdf5_halo():
    s = read_snapshot(HALO, options=ReadOptions(family=Family.HALO))
    assert len(s) == 174312
    assert s.counts == (0, 174312, 0, 0, 0, 0)
    assert s.velocities is None
    assert s.masses is None
    assert s.meta["ids"] == "generated"
    assert np.array_equal(s.ids, np.arange(174312))
    assert np.abs(s.positions.value).max() <= 0.1
    with h5py.File(HALO) as f:
        assert np.array_equal(s.positions.value, f["Coordinates"][...])


@needs_data
@pytest.mark.parametrize(
    ("path", "fmt"), [(GALAXY, "gadget"), (GAS_BE, "gadget"), (SWIFT, "hdf5"), (HALO, "hdf5")]
)
def test_detected_from_contents_not_name(tmp_path, path, fmt):
    assert detect_format(path).name == fmt
    misnamed = tmp_path / "snapshot.txt"
    shutil.copy(path, misnamed)
    assert detect_format(misnamed).name == fmt
    same(read_snapshot(path), read_snapshot(misnamed))


@needs_data
def test_load_run_of_the_gadget_folder():
    run = load_run(DATA / "gadget")
    assert sorted(len(s) for s in run) == [1472, 1472, 60000]


# --------------------------------------------------------------------------- round trips


@pytest.mark.parametrize("fmt", [1, 2])
@pytest.mark.parametrize("order", ["<", ">"])
@pytest.mark.parametrize("precision", ["f4", "f8"])
@pytest.mark.parametrize("num_files", [1, 3])
def test_gadget_round_trip(tmp_path, fmt, order, precision, num_files):
    s = toy()
    files = write_gadget(
        tmp_path / "snap_007",
        s,
        fmt=fmt,
        byte_order=order,
        precision=precision,
        num_files=num_files,
    )
    assert len(files) == num_files
    r = read_snapshot(tmp_path / "snap_007")  # the base name finds snap_007.0
    assert r.meta["format"] == f"gadget{fmt}"
    assert r.meta["byte_order"] == order
    assert r.meta["num_files"] == num_files
    assert r.positions.dtype == np.dtype(precision)
    # The file groups particles by type: compare in that order.
    o = np.argsort(s.family, kind="stable")
    assert np.array_equal(r.ids, s.ids[o])
    assert np.array_equal(r.family, s.family[o])
    want = s.positions.value[o].astype(precision)
    assert np.array_equal(r.positions.value, want)
    assert np.array_equal(r.velocities.value, s.velocities.value[o].astype(precision))
    assert np.array_equal(r.masses.value, s.masses.value[o].astype(precision))
    gas = r.family == 0
    assert np.array_equal(
        r.columns["InternalEnergy"].value[gas],
        s.columns["InternalEnergy"].value[o][gas].astype(precision),
    )
    assert np.isnan(r.columns["InternalEnergy"].value[~gas]).all()
    assert r.time.value == 1.25
    assert r.periodic
    assert np.array_equal(r.box_size.value, [10, 10, 10])


def test_gadget_mass_block_only_for_types_without_massarr(tmp_path):
    s = toy()
    (path,) = write_gadget(tmp_path / "m.dat", s, fmt=1)
    sizes, pos, raw = [], 0, path.read_bytes()
    while pos < len(raw):
        n = int(np.frombuffer(raw[pos : pos + 4], "<i4")[0])
        sizes.append(n)
        pos += n + 8
    # HEAD POS VEL ID MASS U: the halo (one mass) and the single black hole
    # go in Massarr; the other 10 particles have masses of their own.
    n = len(s)
    assert sizes == [256, 12 * n, 12 * n, 4 * n, 4 * (n - 5), 4 * 3]
    head = np.frombuffer(raw[4:260], "<f8", count=6, offset=24)
    bh = s.masses.value[s.family == 5][0]
    assert head.tolist() == [0, 0.5, 0, 0, 0, bh]


def test_hdf5_round_trip_units_masstable_columns(tmp_path):
    s = toy()
    path = write_hdf5(tmp_path / "snap.hdf5", s)
    r = read_snapshot(path)
    o = np.argsort(s.family, kind="stable")
    assert np.array_equal(r.positions.value, s.positions.value[o])
    assert np.array_equal(r.velocities.value, s.velocities.value[o])
    assert np.array_equal(r.masses.value, s.masses.value[o])
    assert np.array_equal(r.ids, s.ids[o])
    assert r.units == GADGET_UNITS
    assert r.meta["units"] == "file"
    assert r.periodic
    assert r.time.value == 1.25
    with h5py.File(path) as f:
        assert "Masses" not in f["PartType1"]  # one mass: MassTable
        assert f["Header"].attrs["MassTable"][1] == 0.5
        assert "Masses" in f["PartType2"]
        assert "InternalEnergy" in f["PartType0"]
        assert "InternalEnergy" not in f["PartType2"]  # all NaN there: left out
        assert "PartType3" not in f
    gas = r.family == 0
    assert np.array_equal(
        r.columns["InternalEnergy"].value[gas], s.columns["InternalEnergy"].value[o][gas]
    )


def test_hdf5_multi_file(tmp_path):
    parts = [
        (np.array([2, 1, 0, 0, 0, 0]), [10, 11], [20]),
        (np.array([1, 2, 0, 0, 0, 0]), [12], [21, 22]),
    ]
    for i, (n, gas_ids, halo_ids) in enumerate(parts):
        with h5py.File(tmp_path / f"snap_003.{i}.hdf5", "w") as f:
            h = f.create_group("Header")
            h.attrs["NumPart_ThisFile"] = n
            h.attrs["NumPart_Total"] = [3, 3, 0, 0, 0, 0]
            h.attrs["MassTable"] = [0, 2.0, 0, 0, 0, 0]
            h.attrs["NumFilesPerSnapshot"] = 2
            h.attrs["Time"] = 0.5
            for t, ids in ((0, gas_ids), (1, halo_ids)):
                g = f.create_group(f"PartType{t}")
                g["Coordinates"] = np.full((len(ids), 3), float(ids[0]))
                g["ParticleIDs"] = np.array(ids, np.uint32)
                if t == 0:
                    g["Masses"] = np.ones(len(ids))
    (snap,) = load_run(tmp_path)  # both pieces: one snapshot
    assert snap.ids.tolist() == [10, 11, 12, 20, 21, 22]
    assert snap.counts == (3, 3, 0, 0, 0, 0)
    assert snap.masses.value.tolist() == [1, 1, 1, 2, 2, 2]
    assert snap.meta["num_files"] == 2


def test_text_csv_with_header_families_time_and_extra_column(tmp_path):
    p = tmp_path / "stars.csv"
    p.write_text(
        "# time = 2.5\nid,x,y,z,mass,type,temperature\n"
        "7,1,2,3,0.5,disk,5000\n8,4,5,6,0.25,bh,0\n9,7,8,9,0.5,3,6000\n"
    )
    s = read_snapshot(p)
    assert s.meta["format"] == "text"
    assert s.ids.tolist() == [7, 8, 9]
    assert s.family.tolist() == [Family.DISK, Family.BLACK_HOLE, Family.BULGE]
    assert s.positions.value.tolist() == [[1, 2, 3], [4, 5, 6], [7, 8, 9]]
    assert s.masses.value.tolist() == [0.5, 0.25, 0.5]
    assert s.time.value == 2.5
    assert s.velocities is None
    assert s.column("temperature").tolist() == [5000, 0, 6000]


def test_text_headerless_six_columns_and_round_trip(tmp_path):
    p = tmp_path / "plain.txt"
    p.write_text("0 0 0 1 2 3\n1 1 1 4 5 6\n")
    s = read_snapshot(p)
    assert s.velocities.value.tolist() == [[1, 2, 3], [4, 5, 6]]
    assert s.meta["ids"] == "generated"
    t = toy()
    same(t, read_snapshot(write_text(tmp_path / "t.txt", t)))
    same(t, read_snapshot(write_text(tmp_path / "t.csv", t, comma=True)))


def test_text_time_column_gives_a_run(tmp_path):
    p = tmp_path / "all.txt"
    p.write_text("t x y z id\n1.0 0 0 0 1\n0.5 9 9 9 1\n1.0 1 1 1 2\n0.5 8 8 8 2\n")
    run = load_run(p)
    assert [s.time.value for s in run] == [0.5, 1.0]
    assert run[0].positions.value[:, 0].tolist() == [9, 8]
    with pytest.raises(SnapshotError, match="2 snapshots"):
        read_snapshot(p)


def test_npy_and_npz(tmp_path):
    arr = np.zeros(3, dtype=[("pos", "f8", 3), ("vel", "f4", 3), ("mass", "f8"), ("id", "u8")])
    arr["pos"] = np.arange(9).reshape(3, 3)
    arr["id"] = [5, 6, 7]
    arr["mass"] = [1, 2, 3]
    np.save(tmp_path / "s.npy", arr)
    s = read_snapshot(tmp_path / "s.npy")
    assert s.positions.value.tolist() == np.arange(9).reshape(3, 3).tolist()
    assert s.ids.tolist() == [5, 6, 7]
    assert s.masses.value.tolist() == [1, 2, 3]
    np.save(tmp_path / "plain.npy", np.ones((4, 3)))
    assert len(read_snapshot(tmp_path / "plain.npy")) == 4
    t = toy()
    r = read_snapshot(write_npz(tmp_path / "t.npz", t))
    same(t, r)
    assert r.units == GADGET_UNITS
    assert r.periodic
    assert r.time.value == 1.25


def test_load_run_sorts_by_time_and_skips_foreign_files(tmp_path):
    for name, time in (("a_10.hdf5", 3.0), ("a_2.hdf5", 1.0), ("a_1.hdf5", 2.0)):
        s = toy()
        write_hdf5(tmp_path / name, Snapshot(**{**s.__dict__, "time": time * s.units.time}))
    (tmp_path / "README").write_bytes(b"\x00\x01 not a snapshot")
    run = load_run(tmp_path)
    assert [s.time.value for s in run] == [1.0, 2.0, 3.0]
    assert [Path(s.source).name for s in run] == ["a_2.hdf5", "a_1.hdf5", "a_10.hdf5"]
    assert len(load_run(str(tmp_path / "a_*.hdf5"))) == 3
    with pytest.raises(SnapshotError, match="none"):
        load_run(str(tmp_path / "nothing_*.dat"))


def test_unknown_column_names_what_there_is():
    with pytest.raises(SnapshotError) as e:
        toy().column("temperature")
    assert "temperature" in str(e.value)
    assert "InternalEnergy" in str(e.value)


# --------------------------------------------------------------------------- corrupt files


def records(blocks, order="<", fmt=1):
    out = b""
    for label, payload in blocks:
        mark = np.array(len(payload), order + "i4").tobytes()
        if fmt == 2:
            out += (
                np.array(8, order + "i4").tobytes()
                + label.ljust(4).encode()
                + np.array(len(payload) + 8, order + "i4").tobytes()
                + np.array(8, order + "i4").tobytes()
            )
        out += mark + payload + mark
    return out


def gadget_blocks(tmp_path):
    s = toy((0, 5, 0, 0, 0, 0))
    (path,) = write_gadget(tmp_path / "ok.g2", s, fmt=2)
    raw = path.read_bytes()
    blocks, pos = [], 0
    while pos < len(raw):
        label = raw[pos + 4 : pos + 8].decode().strip()
        n = int(np.frombuffer(raw[pos + 16 : pos + 20], "<i4")[0])
        blocks.append((label, raw[pos + 20 : pos + 20 + n]))
        pos += 24 + n
    return blocks


@needs_data
def test_truncated_file_names_file_and_block(tmp_path):
    bad = tmp_path / "cut.dat"
    bad.write_bytes(GALAXY.read_bytes()[:900000])  # ends inside the VEL block
    with pytest.raises(SnapshotError) as e:
        read_snapshot(bad)
    msg = str(e.value)
    assert str(bad) in msg
    assert "block VEL" in msg
    assert "720000" in msg
    assert "truncated" in msg
    assert isinstance(e.value, LichtspielError)


@needs_data
def test_end_marker_in_other_byte_order(tmp_path):
    raw = bytearray(GALAXY.read_bytes())
    raw[0:4] = np.array(256, ">i4").tobytes()  # start marker says big-endian
    bad = tmp_path / "mixed.dat"
    bad.write_bytes(bytes(raw))
    with pytest.raises(SnapshotError, match=r"block HEAD: record end marker.*other byte order"):
        read_snapshot(bad)


@needs_data
def test_garbage_first_marker(tmp_path):
    raw = bytearray(GALAXY.read_bytes())
    raw[0:4] = b"\x78\x56\x34\x12"
    bad = tmp_path / "garbage.dat"
    bad.write_bytes(bytes(raw))
    with pytest.raises(SnapshotError) as e:
        read_snapshot(bad)
    assert e.value.block == "block HEAD: record marker"
    assert e.value.found == "78 56 34 12"
    assert "256" in e.value.expected


def test_wrong_block_size(tmp_path):
    blocks = gadget_blocks(tmp_path)
    blocks = [(label, p[:-4] if label == "ID" else p) for label, p in blocks]
    bad = tmp_path / "short_id.g2"
    bad.write_bytes(records(blocks, fmt=2))
    with pytest.raises(SnapshotError) as e:
        read_snapshot(bad)
    assert e.value.block == "block ID"
    assert e.value.expected.startswith("20 or 40 bytes")
    assert e.value.found == "16 bytes"


def test_wrong_size_in_format2_label(tmp_path):
    raw = bytearray(records(gadget_blocks(tmp_path), fmt=2))
    raw[8:12] = np.array(999, "<i4").tobytes()
    bad = tmp_path / "label.g2"
    bad.write_bytes(bytes(raw))
    with pytest.raises(SnapshotError, match=r"block HEAD: size in the label record.*264.*999"):
        read_snapshot(bad)


def test_missing_mass_block(tmp_path):
    blocks = [(label, p) for label, p in gadget_blocks(tmp_path) if label != "MASS"]
    head = bytearray(blocks[0][1])
    head[24 + 8 : 24 + 16] = np.zeros(1, "<f8").tobytes()  # Massarr[1] = 0: masses per particle
    blocks[0] = ("HEAD", bytes(head))
    bad = tmp_path / "nomass.g2"
    bad.write_bytes(records(blocks, fmt=2))
    with pytest.raises(SnapshotError, match="block MASS"):
        read_snapshot(bad)


def test_nall_disagreeing_with_pieces(tmp_path):
    files = write_gadget(tmp_path / "multi", toy(), fmt=1, num_files=2)
    raw = bytearray(files[0].read_bytes())
    raw[4 + 96 : 4 + 100] = np.array(99, "<u4").tobytes()  # Nall[0] (header offset 96)
    files[0].write_bytes(bytes(raw))
    with pytest.raises(SnapshotError, match=r"Nall.*sum of Npart over 2 file"):
        read_snapshot(files[0])


def test_hdf5_dataset_length_disagrees_with_header(tmp_path):
    path = write_hdf5(tmp_path / "s.hdf5", toy())
    with h5py.File(path, "r+") as f:
        del f["PartType2/Velocities"]
        f["PartType2/Velocities"] = np.zeros((4, 3))
    with pytest.raises(SnapshotError) as e:
        read_snapshot(path)
    assert e.value.block == "dataset /PartType2/Velocities"
    assert "NumPart_ThisFile[2] = 5" in e.value.expected
    assert e.value.found == "shape (4, 3)"


def test_truncated_hdf5(tmp_path):
    path = write_hdf5(tmp_path / "s.hdf5", toy())
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(SnapshotError, match=str(path)):
        read_snapshot(path)


def test_text_errors_name_line_and_column(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("x,y,z,mass\n1,2,3,4\n1,2,oops,4\n")
    with pytest.raises(SnapshotError, match=r"line 3, column 'z'.*a number.*'oops'"):
        read_snapshot(p)
    p.write_text("x y z\n1 2 3\n1 2\n")
    with pytest.raises(SnapshotError, match=r"line 3: expected 3 columns, found 2"):
        read_snapshot(p)
    p.write_text("x y z type\n1 2 3 disk\n1 2 3 comet\n")
    with pytest.raises(SnapshotError, match=r"line 3, column 'type'.*'comet'"):
        read_snapshot(p)
    p.write_text("x y mass\n1 2 3\n")
    with pytest.raises(SnapshotError, match="no z"):
        read_snapshot(p, format="text")


def test_unrecognised_file(tmp_path):
    p = tmp_path / "noise.bin"
    p.write_bytes(bytes(range(7, 200)))
    with pytest.raises(SnapshotError, match=r"file signature.*first bytes 07 08"):
        read_snapshots(p)


# --------------------------------------------------------------------------- a peer reads our files


@pytest.mark.parametrize("kind", ["gadget2-be", "gadget1-le", "hdf5"])
def test_pynbody_reads_what_we_write(tmp_path, kind):
    pynbody = pytest.importorskip("pynbody")
    s = toy((0, 6, 5, 0, 0, 0))
    if kind == "hdf5":
        path = write_hdf5(tmp_path / "peer.hdf5", s)
    else:
        fmt, order = (2, ">") if kind == "gadget2-be" else (1, "<")
        (path,) = write_gadget(tmp_path / "peer.dat", s, fmt=fmt, byte_order=order)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pynbody guesses units for our files
        f = pynbody.load(str(path))
        o = np.argsort(s.family, kind="stable")
        assert np.array_equal(np.asarray(f["iord"]), s.ids[o])
        np.testing.assert_allclose(np.asarray(f["pos"]), s.positions.value[o], rtol=1e-6)
        np.testing.assert_allclose(np.asarray(f["vel"]), s.velocities.value[o], rtol=1e-6)
        np.testing.assert_allclose(np.asarray(f["mass"]), s.masses.value[o], rtol=1e-6)


def test_multi_file_gadget_with_nall_zero_uses_the_pieces_npart(tmp_path):
    s = toy()
    files = write_gadget(tmp_path / "ic", s, fmt=2, byte_order=">", num_files=2)
    for f in files:  # IC writers often leave Nall (and NumFiles' partner fields) 0
        raw = bytearray(f.read_bytes())
        raw[16 + 4 + 96 : 16 + 4 + 120] = bytes(24)
        f.write_bytes(bytes(raw))
    r = read_snapshot(files[0])
    assert r.meta["nall"] == [0] * 6
    assert r.counts == s.counts
    o = np.argsort(s.family, kind="stable")
    assert np.array_equal(r.ids, s.ids[o])
    assert np.array_equal(r.positions.value, s.positions.value[o].astype(np.float32))
