#!/usr/bin/python3
"""A stereo recording written the way a ROS user's own script would, with ROS's Python rosbag
library (not vfix's writer): the test's check that `vfix detect FILE.bag` reads bags it did not
write. Each camera in an optical frame of its own, rgb8 images, the left camera's pose in
base_link on /tf at every frame (as from a motion-capture system), header stamps offset.

Usage: bag_from_dataset.py DATASET PPM_DIR OUT.bag OFFSET_S
  DATASET: a vfix dataset folder (calib/left.yaml, calib/right.yaml, frames.csv, camera_poses.txt)
  PPM_DIR: its images as binary PPM (P6), named as in frames.csv with the extension .ppm
"""
import csv
import os
import sys

import rosbag
import rospy
import yaml
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import CameraInfo, Image
from tf2_msgs.msg import TFMessage


def camera_info(path, frame):
    with open(path) as f:
        c = yaml.safe_load(f)
    m = CameraInfo()
    m.header.frame_id = frame
    m.width, m.height = c["image_width"], c["image_height"]
    m.distortion_model = c["distortion_model"]
    m.D = c["distortion_coefficients"]["data"]
    m.K = c["camera_matrix"]["data"]
    m.R = c["rectification_matrix"]["data"]
    m.P = c["projection_matrix"]["data"]
    return m


def read_ppm(path):
    with open(path, "rb") as f:
        data = f.read()
    fields, at = [], 0
    while len(fields) < 4:  # P6, width, height, maxval; '#' comments allowed
        while data[at:at + 1].isspace():
            at += 1
        if data[at:at + 1] == b"#":
            at = data.index(b"\n", at) + 1
            continue
        end = at
        while not data[end:end + 1].isspace():
            end += 1
        fields.append(data[at:end])
        at = end
    assert fields[0] == b"P6" and fields[3] == b"255", path
    return int(fields[1]), int(fields[2]), data[at + 1:]


def main():
    dataset, ppm_dir, out, offset = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4])
    frames = {"left": "camera_left_optical", "right": "camera_right_optical"}
    infos = {side: camera_info(os.path.join(dataset, "calib", side + ".yaml"), frame) for side, frame in frames.items()}
    poses = {}
    with open(os.path.join(dataset, "camera_poses.txt")) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            v = line.split()
            poses[round(float(v[0]), 6)] = [float(x) for x in v[1:]]
    with rosbag.Bag(out, "w") as bag, open(os.path.join(dataset, "frames.csv")) as f:
        for seq, row in enumerate(csv.DictReader(f)):
            stamp = rospy.Time.from_sec(offset + float(row["stamp"]))
            tx, ty, tz, qx, qy, qz, qw = poses[round(float(row["stamp"]), 6)]
            t = TransformStamped()
            t.header.stamp = stamp
            t.header.frame_id = "base_link"
            t.child_frame_id = frames["left"]
            t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = tx, ty, tz
            t.transform.rotation.x, t.transform.rotation.y = qx, qy
            t.transform.rotation.z, t.transform.rotation.w = qz, qw
            bag.write("/tf", TFMessage([t]), stamp)
            for side in ("left", "right"):
                width, height, pixels = read_ppm(os.path.join(ppm_dir, os.path.splitext(row[side])[0] + ".ppm"))
                image = Image()
                image.header.seq = seq
                image.header.stamp = stamp
                image.header.frame_id = frames[side]
                image.width, image.height = width, height
                image.encoding = "rgb8"
                image.step = 3 * width
                image.data = pixels
                bag.write("/stereo/%s/image_raw" % side, image, stamp)
                info = infos[side]
                info.header.seq = seq
                info.header.stamp = stamp
                bag.write("/stereo/%s/camera_info" % side, info, stamp)


if __name__ == "__main__":
    main()
