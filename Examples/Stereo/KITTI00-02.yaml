%YAML:1.0
# KITTI odometry sequences 00-02 (rectified grayscale image_0/image_1, 1241x376, 10 Hz): published calibration.
# ORB-SLAM2 settings format plus dfslam keys; every key is described in docs/settings.md.

#---------------------------------------------------------------------------------------------
# Camera: pinhole intrinsics in pixels, OpenCV radial-tangential distortion k1 k2 p1 p2 [k3]
#---------------------------------------------------------------------------------------------
Camera.fx: 718.856
Camera.fy: 718.856
Camera.cx: 607.1928
Camera.cy: 185.2157

Camera.k1: 0.0
Camera.k2: 0.0
Camera.p1: 0.0
Camera.p2: 0.0

Camera.width: 1241
Camera.height: 376

# Frames per second of the sequence
Camera.fps: 10.0

# Channel order of colour images (1: RGB, 0: BGR; grayscale images ignore it)
Camera.RGB: 1

# Stereo baseline times fx (pixels * metres)
Camera.bf: 386.1448

# Close/far point threshold, in multiples of the baseline
ThDepth: 35.0

#---------------------------------------------------------------------------------------------
# Keypoint detector (FAST on a grid over a scale pyramid), shared by every descriptor
#---------------------------------------------------------------------------------------------
ORBextractor.nFeatures: 2000
ORBextractor.scaleFactor: 1.2
ORBextractor.nLevels: 8
ORBextractor.iniThFAST: 20
ORBextractor.minThFAST: 7

#---------------------------------------------------------------------------------------------
# dfslam keys (defaults shown)
#---------------------------------------------------------------------------------------------
# Local descriptor: "orb" (256-bit, Hamming) or "tfeat" (128-D float, L2)
Descriptor.type: "orb"
# TFeat network (ONNX) and the executor running it: "native" or "opencv"
Descriptor.model: "../../models/tfeat.onnx"
Descriptor.executor: "native"
# Vocabulary file; "" means it is given on the command line
Vocabulary.path: ""
# Descriptor distance thresholds of the matcher, per descriptor type
Matcher.orb.strict: 50
Matcher.orb.loose: 100
Matcher.orb.ratio: 0.75
# TFeat: measured with the shipped models/tfeat.onnx (docs/settings.md); another model needs its own
Matcher.tfeat.strict: 0.6
Matcher.tfeat.loose: 1.2
Matcher.tfeat.ratio: 0.8
# 1: run local mapping and loop closing inline, so runs are reproducible
System.deterministic: 0
