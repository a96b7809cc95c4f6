#!/usr/bin/env python3
"""Writes the seed corpus fuzz/corpus/<target>/seed-* (small valid inputs and a
few near misses). Run from anywhere; it overwrites only seed-* files, so the
inputs kept from findings (crash-*, oom-*, ...) stay."""
import math
import pathlib
import struct
import zlib

ROOT = pathlib.Path(__file__).resolve().parent
REPO = ROOT.parent
CORPUS = ROOT / "corpus"


def put(target, name, data):
    d = CORPUS / target
    d.mkdir(parents=True, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    (d / ("seed-" + name)).write_bytes(data)


def png(width, height, bit_depth, color_type, rows):
    """A PNG of raw scanlines (filter 0) given as bytes per row."""
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
    ihdr = struct.pack(">IIBBBBB", width, height, bit_depth, color_type, 0, 0, 0)
    raw = b"".join(b"\x00" + r for r in rows)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) +
            chunk(b"IEND", b""))


def f32(*v):
    return struct.pack("<%df" % len(v), *v)


def u32(*v):
    return struct.pack("<%dI" % len(v), *v)


def main():
    # --- calibration XML: the committed real files and the smallest accepted ones
    put("lcp", "param_a.lcp", (REPO / "data/calib/param_a/lidar.lcp").read_bytes())
    put("lcp", "minimal.lcp",
        "<a><boresights><item><imu_ex>1</imu_ex><imu_ey>2</imu_ey><imu_ez>3</imu_ez>"
        "<pos_dx>0.1</pos_dx><pos_dy>0</pos_dy><pos_dz>-0.2</pos_dz></item></boresights></a>\n")
    put("lcp", "missing.lcp", "<a><boresights><item><imu_ex>x</imu_ex></item></boresights></a>\n")
    put("ccp", "param_a.ccp", (REPO / "data/calib/param_a/camera.ccp").read_bytes())
    put("ccp", "minimal.ccp",
        "<b><Camera><ID>Ladybug_CameraNo0</ID></Camera><Camera><ID>Ladybug_Center</ID>"
        "<BoresightParameters><LeverArm><DX>0</DX><DY>0</DY><DZ>0.1</DZ></LeverArm>"
        "<Rotation><EX>1</EX><EY>-1</EY><EZ>179</EZ></Rotation></BoresightParameters></Camera></b>\n")

    # --- ground truth
    header = "ImNum Cam CamImNm Rotate Error GPSTime Index Filename East North Height Omega Phi Kappa img_h img_w\n"
    rows = "".join("%d 0 %d 0 0 %.6f %d Pano_%04d.tif %.4f %.4f %.4f %.3f %.3f %.3f 4000 8000\n" %
                   (i, i, 387000.5 + 0.2 * i, i, i, 373000.0 + i, 3950000.0 - i, 35.2, 0.1, -0.2, 90.0 + i)
                   for i in range(3))
    put("ground_truth", "three_rows.txt", header + rows)
    put("ground_truth", "no_header_crlf.txt", rows.replace("\n", "\r\n"))
    put("ground_truth", "windows_path.txt", header + "0 0 0 0 0 1.5 0 C:\\seq\\img.jpg 1 2 3 0 0 0 2 4\n")

    # --- LiDAR scans
    put("lidar_scan", "three_points.bin", f32(1, 2, 3, 10, -4, 0.5, 1, 200, 0.1, 0, 30, 7))
    put("lidar_scan", "non_finite.bin", f32(math.nan, 0, 0, 1, 1, math.inf, 0, 1, 0, 0, 0, 0))
    put("lidar_scan", "empty.bin", b"")

    # --- depth PNGs
    put("depth_png", "depth16_4x3.png",
        png(4, 3, 16, 0, [struct.pack(">4H", *(1000 * (r + 1) + c for c in range(4))) for r in range(3)]))
    put("depth_png", "gray8_2x2.png", png(2, 2, 8, 0, [b"\x01\x02", b"\x03\x04"]))
    put("depth_png", "rgb8_1x1.png", png(1, 1, 8, 2, [b"\x10\x20\x30"]))

    # --- configuration (YAML, then NUL and --set lines)
    sample = (REPO / "config/sample.yaml").read_text()
    put("config", "sample.yaml", sample)
    put("config", "sample_with_sets.yaml",
        sample + "\0depth.densifier.method=panodars\nfeatures.max_features=500\nevaluation.kitti.lengths=[10, 20]\n")
    put("config", "sets_only.yaml", "\0seed=3\ndataset.path=/tmp/x\noutput.frame=utm\n")

    # --- trajectories
    put("tum", "three.txt", "# timestamp tx ty tz qx qy qz qw\n"
        "0.0 0 0 0 0 0 0 1\n0.1 1.0 0.0 0.0 0 0 0.0998 0.995\n0.2,2.0,0.1,0,0,0,0.198,0.980\n")
    put("tum", "utm.txt", "387000.123456789 373000.1234 3950000.5678 35.2 0.01 -0.02 0.7 0.71\n")
    ident = "1 0 0 0 0 1 0 0 0 0 1 0\n"
    put("kitti", "two.txt", ident + "0.995 -0.0998 0 1 0.0998 0.995 0 0 0 0 1 0\n")
    put("kitti", "two_with_times.txt", ident + ident + "\0" + "0.0\n0.1\n")

    # --- PanoDARS network: conv 3->2 k3 s2 p1, relu | conv 2->1 k1, upsample 2, exp
    net = b"HDPVCNN1" + u32(5, 2, 3) + f32(0.485, 0.456, 0.406) + f32(0.229, 0.224, 0.225)
    net += u32(1, 3, 2, 3, 2, 1, 1) + f32(*[0.01 * i for i in range(2 * 3 * 9)]) + f32(0.1, -0.1)
    net += u32(2)
    net += u32(1, 2, 1, 1, 1, 0, 1) + f32(0.5, 0.25) + f32(0.0)
    net += u32(3, 2) + u32(4) + b"HDPVEND!"
    put("cnn", "tiny_net.bin", net)
    put("cnn", "truncated.bin", net[:60])

    # --- vocabulary: k = 2, L = 1, a root and two leaves
    def node(centroid, first_child, num_children, word, idf):
        return centroid + u32(first_child, num_children, word) + struct.pack("<d", idf)
    voc = b"HDPVVOC1" + u32(1, 2, 1, 10) + struct.pack("<Q", 1) + u32(4, 3, 2)
    voc += node(b"\x00" * 32, 1, 2, 0xffffffff, 0.0)
    voc += node(b"\x00" * 32, 0, 0, 0, 0.7)
    voc += node(b"\xff" * 32, 0, 0, 1, 1.2)
    put("vocabulary", "k2_l1.voc", voc)
    # k = 2, L = 2: root, two inner nodes, four leaves
    voc2 = b"HDPVVOC1" + u32(1, 2, 2, 10) + struct.pack("<Q", 7) + u32(8, 7, 4)
    voc2 += node(b"\x00" * 32, 1, 2, 0xffffffff, 0.0)
    voc2 += node(b"\x0f" * 32, 3, 2, 0xffffffff, 0.0)
    voc2 += node(b"\xf0" * 32, 5, 2, 0xffffffff, 0.0)
    for w, c in enumerate([b"\x00", b"\x0f", b"\xf0", b"\xff"]):
        voc2 += node(c * 32, 0, 0, w, 0.5 + w)
    put("vocabulary", "k2_l2.voc", voc2)


if __name__ == "__main__":
    main()
