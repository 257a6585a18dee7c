#!/usr/bin/env bash
# Seeds for the fuzz targets (fuzz/seeds/<target>), all made here: a 1.1 s simulated bag (IMU and
# GNSS), ROS messages serialized by Debian's Python messages (an IMU sample, a fix, an 8x6 mono8 image,
# a PNG and a JPEG of it), a few lines of every text format, and the shipped configs. No shared data
# is copied in. Needs the release binary (cargo build --release).
#   scripts/fuzz-corpus.sh
set -euo pipefail
cd "$(dirname "$0")/.."
c=fuzz/seeds
rm -rf "$c" && mkdir -p "$c"/{bag,messages,text,config}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
./target/release/icgvins sim --scenario robot --duration 1.1 --no-camera --seed 1 --out "$tmp/sim" >/dev/null
# Bags: ten IMU samples, a fix and an 8x6 image in three chunks, written by Debian's rosbag
# (uncompressed and bz2), and the first cut short (a recording that was killed: the unindexed path).
/usr/bin/python3 - "$c/bag" <<'PY'
import sys, rosbag, rospy
from sensor_msgs.msg import Imu, NavSatFix, Image
out = sys.argv[1]
for name, comp in (("small.bag", "none"), ("small_bz2.bag", "bz2")):
    with rosbag.Bag(f"{out}/{name}", "w", compression=comp, chunk_threshold=600) as b:
        for k in range(10):
            t = rospy.Time(1000, k * 5_000_000)
            m = Imu(); m.header.stamp = t; m.linear_acceleration.z = -9.8
            b.write("/imu0", m, t)
        f = NavSatFix(); f.header.stamp = rospy.Time(1000, 0); f.latitude, f.longitude = 30.5, 114.3
        f.position_covariance = [0.04, 0, 0, 0, 0.04, 0, 0, 0, 0.09]; f.position_covariance_type = 2
        b.write("/gnss0", f, rospy.Time(1000, 0))
        i = Image(); i.header.stamp = rospy.Time(1000, 0); i.width, i.height, i.encoding, i.step = 8, 6, "mono8", 8
        i.data = bytes(range(48)); b.write("/cam0", i, rospy.Time(1000, 0))
data = open(f"{out}/small.bag", "rb").read()
open(f"{out}/truncated.bag", "wb").write(data[: len(data) * 2 // 3])
PY
/usr/bin/python3 - "$c/messages" <<'PY'
import io, struct, sys, zlib
from sensor_msgs.msg import Imu, NavSatFix, Image, CompressedImage
out = sys.argv[1]
def save(name, msg):
    b = io.BytesIO(); msg.serialize(b); open(f"{out}/{name}", "wb").write(b.getvalue())
m = Imu(); m.angular_velocity.x = 0.01; m.linear_acceleration.z = -9.8; save("imu", m)
f = NavSatFix(); f.latitude, f.longitude, f.altitude = 30.5, 114.3, 20.0
f.position_covariance = [0.04, 0, 0, 0, 0.04, 0, 0, 0, 0.09]; f.position_covariance_type = 2; save("navsatfix", f)
w, h = 8, 6
pix = bytes((x * 30 + y * 10) % 256 for y in range(h) for x in range(w))
i = Image(); i.width, i.height, i.encoding, i.step, i.data = w, h, "mono8", w, pix; save("image_mono8", i)
def chunk(t, d): return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xffffffff)
png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)) \
    + chunk(b"IDAT", zlib.compress(b"".join(b"\x00" + pix[y*w:(y+1)*w] for y in range(h)))) + chunk(b"IEND", b"")
ci = CompressedImage(); ci.format, ci.data = "mono8; png compressed", png; save("compressed_png", ci)
PY
# Text: the first byte picks the reader (fuzz/fuzz_targets/text.rs).
t() { printf "\\x$(printf %02x "$1")" > "$c/text/$2"; cat >> "$c/text/$2"; }
printf '#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n1403715273262142976,-0.0991,0.1417,0.0237,8.1394,-1.9271,-2.4271\n1403715273267142912,-0.0998,0.1417,0.0223,8.2538,-1.9353,-2.4271\n' | t 0 euroc_imu
printf '#t,p,q,v,bw,ba\n1403715273262142976,0.878,2.183,0.948,0.069,-0.824,-0.106,-0.551,0.001,0.001,-0.002,-0.002,0.021,0.077,-0.018,0.065,0.030\n' | t 1 euroc_gt
printf '357000.000 0.0001 -0.0002 0.0003 0.001 -0.002 -0.049\n357000.005 0.0001 -0.0002 0.0003 0.001 -0.002 -0.049\n' | t 2 i2nav_imu
printf '357000.000 30.4447 114.4718 20.9 0.005 0.004 0.008\n357001.000 30.4447 114.4718 20.9 0.005 0.004 0.008\n' | t 3 i2nav_gnss
head -3 "$tmp/sim/groundtruth.tum" | t 4 tum
printf '# t bg ba\n1000.0 1.0 2.0 3.0 4.0 5.0 6.0\n' | t 5 imu_err
head -3 "$tmp/sim/groundtruth.tum" | t 6 trajectory
printf '1544590798702427008,0.99,0.01,0.02,0.01,0.1,0.2,0.3,0.001,0.002,0.003,0.1,0.2,9.8,0.1,0.2,0.3\n' | t 7 kaist_xsens
printf '1544590798702427008,37.5,126.9,332000.0,4140000.0,30.0,4,10,0.5,0.02,0.02,0.04,0,0,0,0,0\n' | t 8 kaist_vrs
printf '1544590798702427008,1,0,0,332000.0,0,1,0,4140000.0,0,0,1,30.0\n' | t 9 kaist_pose
printf '1544590798702427008\n1544590798802427008\n' | t 10 kaist_stamps
printf 'R: 1 0 0 0 1 0 0 0 1\nT: 0.1 0.2 0.3\n' | t 11 kaist_extrinsic
printf '%%YAML:1.0\nT_BS:\n  cols: 4\n  rows: 4\n  data: [0.0, -1.0, 0.0, -0.02,\n         1.0, 0.0, 0.0, -0.06,\n         0.0, 0.0, 1.0, 0.01,\n         0.0, 0.0, 0.0, 1.0]\nresolution: [752, 480]\nintrinsics: [458.654, 457.296, 367.215, 248.375] #fu, fv, cu, cv\ndistortion_coefficients: [-0.2834, 0.0740, 0.0002, 1.8e-05]\n' | t 12 euroc_sensor
printf '# t x y z qx qy qz qw vx vy vz P_pp(6) P_vv(6) P_aa(6)\n1000.0 1 2 3 0 0 0 1 0.1 0.2 0.3 1e-4 0 0 1e-4 0 1e-4 nan nan nan nan nan nan 1e-6 0 0 1e-6 0 1e-6\n' | t 13 covariance
cp config/*.yaml "$c/config/"
echo "corpus: $(find "$c" -type f | wc -l) seeds, $(du -sh "$c" | cut -f1)"
