%YAML:1.0
# TUM RGB-D freiburg1 (Kinect, 640x480, 30 Hz): published calibration of the benchmark.
# ORB-SLAM2 settings format plus dfslam keys; every key is described in docs/settings.md.

#---------------------------------------------------------------------------------------------
# Camera: pinhole intrinsics in pixels, OpenCV radial-tangential distortion k1 k2 p1 p2 [k3]
#---------------------------------------------------------------------------------------------
Camera.fx: 517.306408
Camera.fy: 516.469215
Camera.cx: 318.643040
Camera.cy: 255.313989

Camera.k1: 0.262383
Camera.k2: -0.953104
Camera.p1: -0.005358
Camera.p2: 0.002628
Camera.k3: 1.163314

Camera.width: 640
Camera.height: 480

# Frames per second of the sequence
Camera.fps: 30.0

# Channel order of colour images (1: RGB, 0: BGR; grayscale images ignore it)
Camera.RGB: 1

# IR projector baseline times fx, approximately (pixels * metres)
Camera.bf: 40.0

# Close/far point threshold, in multiples of the baseline
ThDepth: 40.0

# Raw depth value per metre of depth
DepthMapFactor: 5000.0

#---------------------------------------------------------------------------------------------
# Keypoint detector (FAST on a grid over a scale pyramid), shared by every descriptor
#---------------------------------------------------------------------------------------------
ORBextractor.nFeatures: 1000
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
