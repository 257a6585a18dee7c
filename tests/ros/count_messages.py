#!/usr/bin/python3
"""Subscribes to the simulator's topics and prints how many messages of each type arrived, for the
`rosbag play` test (run with Debian's /usr/bin/python3 and a ROS_MASTER_URI)."""
import os
import sys
import time

import rospy
from sensor_msgs.msg import Image, Imu, NavSatFix

counts = {"/imu0": 0, "/gnss0": 0, "/cam0": 0}


def counter(topic):
    def cb(_msg):
        counts[topic] += 1
    return cb


rospy.init_node("icgvins_count", anonymous=True, disable_signals=True)
rospy.Subscriber("/imu0", Imu, counter("/imu0"), queue_size=100000)
rospy.Subscriber("/gnss0", NavSatFix, counter("/gnss0"), queue_size=10000)
rospy.Subscriber("/cam0", Image, counter("/cam0"), queue_size=10000)
last = {"t": None, "n": 0}
print("ready", flush=True)
deadline = time.time() + float(sys.argv[1])
# Done at the deadline, or 3 s after the last message once messages have come.
while time.time() < deadline and not rospy.is_shutdown():
    n = sum(counts.values())
    if n != last["n"]:
        last["n"], last["t"] = n, time.time()
    if last["t"] is not None and time.time() - last["t"] > 3.0:
        break
    time.sleep(0.05)
print(" ".join(f"{k}={v}" for k, v in counts.items()), flush=True)
# rospy's connection threads would keep the process alive.
os._exit(0)
