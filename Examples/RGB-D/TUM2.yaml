%YAML:1.0
# TUM RGB-D freiburg2 (Kinect, 640x480, 30 Hz): published calibration of the benchmark.
# ORB-SLAM2 settings format plus dfslam keys; every key is described in docs/settings.md.

#---------------------------------------------------------------------------------------------
# Camera: pinhole intrinsics in pixels, OpenCV radial-tangential distortion k1 k2 p1 p2 [k3]
#---------------------------------------------------------------------------------------------
Camera.fx: 520.908620
Camera.fy: 521.007327
Camera.cx: 325.141442
Camera.cy: 249.701764

Camera.k1: 0.231222
Camera.k2: -0.784899
Camera.p1: -0.003257
Camera.p2: -0.000105
Camera.k3: 0.917205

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
DepthMapFactor: 5208.0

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
