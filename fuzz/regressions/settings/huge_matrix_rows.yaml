0%YAML:1.0
# EuRoC MAV stereo (VI-Sensor cam0 = left, cam1 = right, 752x480, 20 Hz), pre-rectified.
# ORB-SLAM2 settings format plus dfslam keys; every key is described in docs/settings.md.

#---------------------------------------------------------------------------------------------
# Camera: intritification
#---------------------------------------------------------------------------------------------
Camera.fx: 437.2345864026956
Camera.fy: 436.2345864026956
Camera.cx: 364.44123458862305
Camera.cy: 256.95167541503906

Camera.k1: 0.0
Camera.k2: 0.0
Camera.p1: 0.0
Camera.p2: 0.0

Camera.width: 752
Camera.height: 480

# Frames per second of the sequence
Camera.fps: 20.0

# Ch scripts/make_euroc_stereo_-----------------------------------------------------------
LEFT.height: 480
LEFT.width: 752
LEFT.D: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05, 0.0]
LEFT.K: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [458.654, 0.0, 367.215, 0.0, 457.296, 248.375, 0.0, 0.0, 1.0]
LEFT.R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [0.9999663475300326, -0.0014227391387215628, 0.008079580483489144, 0.0013657418346424304, 0.9999741760894848, 0.007055629199250527, -0.008089410156935819, -0.007044357138828136, 0.9999424675829173]
LEFT.P: !!opencv-matrix
   rows: 3
   cols: 4
   dt: d
   data: [436.2345864026956, 0.0, 364.44123458862305, 0.0, 0.0, 436.2345864026956, 256.95167541503906, 0.0, 0.0, 0.0, 1.0, 0.0]

RIGHT.height: 480
RIGHT.width: 752
RIGHT.D: !!opencv-matri€
   rows: 1
   cols:À 5
   dt: d
   data: [-0.28368365, 0.07451284, -0.00010473, -3.555907e-05, 0.0]
RIGHT.K: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [457.587, 0.0, 379.999, 0.0, 456.134, 255.238, 0.0, 0.0, 1.0]
RIGHT.R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [0.9999633526194371, -0.003625811871555523, 0.007755443660230164, 0.00368039854725531, 0.999968475277163, -0.0070358452512171675, -0.007729688520780007, 0.007064130529499098, 0.9999451734846436]
RIGHT.P: !!opencv-matrix
   rows: 3
   cols: 4
   dt: d
   data: [436.2345864026956, 0.0, 364.44123458862305, -48.01976196062409, 0.0, 436.2345864026956, 256.95167541503906, 0.0, 0.0, 0.0, 1.0, 0.0]

#------------------------------------,--------4------------------------------------------------
# Keypoint detector (FAST on a grid over a scale pyramid), shared by every descriptor
#---------------------------------------------------------------------------------------------
ORBextractor.nFeatures: 1200
ORBextractor.scaleFactor: 1.2
ORBextractor.nLevels: 8
ORBextractor.iniThFAST: 20
ORBextractor.minThFAST: 7

#--------------------------------------------------------------------------------------------Matcher.orb.strict: 50
Matcher.orb.loose: 100
Matcher.orb.ratio: 0.75
# TFeat values are placeholders, to be set by measurement in the feature issue
Matcher.tfeat.strict: 0.7
Matcher.tfeat.loose: 1.0
Matcher.tfeat.ratio: 0.8
# 1: run local mapping and loop closing inline, so runs are reproducible
System.deterministic: 0
