#!/usr/bin/env python3
"""Write a ROS 2 bag as `ros2 bag record` would, with the `rosbags` package: the robot's
topics of a scantwin recording, each message decoded and serialised again by rosbags'
own CDR code, plus a /tf_static with the lidar's and the IMU's mounts and an unused
/rosout topic. Optionally a defect, for the malformed-bag tests.

Usage:
  write_bag.py SIM.mcap OUT {mcap|sqlite3} --laser X Y Z QX QY QZ QW [--defect NAME]

OUT is the rosbag2 directory to create (it must not exist). The recording's /scan,
/imu and /joint_states are written on the same topics, timestamped with their log
times, in the recording's order; /truth/* topics are left out (a robot has none).
Defects (each makes a bag scantwin must refuse):
  no-scan          no /scan topic
  scan-wrong-type  /scan is a std_msgs/msg/String
  no-wheels        no /joint_states (and no /odom)
  empty-scan       the fifth LaserScan has no ranges
  nan-time         the fifth LaserScan has time_increment NaN
  bad-stamp        the fifth LaserScan's stamp has nanosec >= 1e9
  tf-garbage       /tf_static holds bytes that are not a TFMessage
  tf-wrong-type    /tf_static is a std_msgs/msg/String
  tf-no-laser      /tf_static has no transform to the laser's frame
  tf-nan           the laser's transform has a NaN translation
  imu-wrong-type   /imu is a sensor_msgs/msg/Temperature
  joints-renamed   the JointState's joints are not the wheels scantwin looks for
Prints one JSON object: {"bag": OUT, "messages": N}.
"""

import argparse
import json
import sys

from mcap.reader import make_reader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

TYPES = {
    "/scan": "sensor_msgs/msg/LaserScan",
    "/scan/points": "sensor_msgs/msg/PointCloud2",
    "/imu": "sensor_msgs/msg/Imu",
    "/joint_states": "sensor_msgs/msg/JointState",
}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("recording")
    parser.add_argument("out")
    parser.add_argument("storage", choices=["mcap", "sqlite3"])
    parser.add_argument("--laser", nargs=7, type=float, required=True)
    parser.add_argument("--defect", default=None)
    args = parser.parse_args()
    defect = args.defect

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    Time = T["builtin_interfaces/msg/Time"]
    Header = T["std_msgs/msg/Header"]
    String = T["std_msgs/msg/String"]

    def transform(child, xyz, quat):
        return T["geometry_msgs/msg/TransformStamped"](
            header=Header(stamp=Time(sec=0, nanosec=0), frame_id="base_link"),
            child_frame_id=child,
            transform=T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](x=xyz[0], y=xyz[1], z=xyz[2]),
                rotation=T["geometry_msgs/msg/Quaternion"](
                    x=quat[0], y=quat[1], z=quat[2], w=quat[3]
                ),
            ),
        )

    laser = args.laser
    laser_xyz = [float("nan"), 0.0, 0.0] if defect == "tf-nan" else laser[:3]
    transforms = [transform("imu_link", [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])]
    if defect != "tf-no-laser":
        transforms.append(transform("laser", laser_xyz, laser[3:]))
    tf = T["tf2_msgs/msg/TFMessage"](transforms=transforms)

    storage = StoragePlugin.MCAP if args.storage == "mcap" else StoragePlugin.SQLITE3
    count = 0
    scans = 0
    with open(args.recording, "rb") as f, Writer(
        args.out, version=8, storage_plugin=storage
    ) as writer:
        if defect == "tf-wrong-type":
            tf_conn = writer.add_connection("/tf_static", "std_msgs/msg/String", typestore=ts)
            tf_bytes = ts.serialize_cdr(String(data="base_link laser"), "std_msgs/msg/String")
        else:
            tf_conn = writer.add_connection(
                "/tf_static", "tf2_msgs/msg/TFMessage", typestore=ts
            )
            tf_bytes = (
                b"\x00\x01\x00\x00\x07\x00\x00\x00garbage"
                if defect == "tf-garbage"
                else ts.serialize_cdr(tf, "tf2_msgs/msg/TFMessage")
            )
        rosout = writer.add_connection("/rosout", "std_msgs/msg/String", typestore=ts)
        connections = {}
        present = {c.topic for c in make_reader(f).get_summary().channels.values()}
        f.seek(0)
        for topic, msgtype in TYPES.items():
            if topic not in present:
                continue
            if topic == "/scan" and defect == "no-scan":
                continue
            if topic == "/joint_states" and defect == "no-wheels":
                continue
            if topic == "/scan" and defect == "scan-wrong-type":
                msgtype = "std_msgs/msg/String"
            if topic == "/imu" and defect == "imu-wrong-type":
                msgtype = "sensor_msgs/msg/Temperature"
            connections[topic] = (writer.add_connection(topic, msgtype, typestore=ts), msgtype)

        first = True
        for _schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            if first:
                writer.write(tf_conn, message.log_time, tf_bytes)
                writer.write(
                    rosout,
                    message.log_time,
                    ts.serialize_cdr(String(data="recording"), "std_msgs/msg/String"),
                )
                first = False
            if channel.topic not in connections:
                continue
            conn, msgtype = connections[channel.topic]
            source_type = TYPES[channel.topic]
            msg = ts.deserialize_cdr(message.data, source_type)
            if msgtype != source_type:
                if msgtype == "std_msgs/msg/String":
                    msg = String(data="not a scan")
                else:
                    msg = T[msgtype](header=msg.header, temperature=20.0, variance=0.0)
            elif channel.topic == "/scan":
                if scans == 4:
                    if defect == "empty-scan":
                        msg.ranges = msg.ranges[:0]
                        msg.intensities = msg.intensities[:0]
                    elif defect == "nan-time":
                        msg.time_increment = float("nan")
                    elif defect == "bad-stamp":
                        msg.header.stamp = Time(sec=msg.header.stamp.sec, nanosec=1_500_000_000)
                scans += 1
            elif channel.topic == "/joint_states" and defect == "joints-renamed":
                msg.name = ["wheel_left_joint", "wheel_right_joint"]
            writer.write(conn, message.log_time, ts.serialize_cdr(msg, msgtype))
            count += 1
    json.dump({"bag": args.out, "messages": count}, sys.stdout)


if __name__ == "__main__":
    main()
