"""Out of the lab: a trained policy as an ONNX model with a sidecar that names the joints, their
order, the bounds and the control period (export), and what a deployment needs to read it back
without torch (sidecar). The deploy node and the stand-in robot are in nodes/."""
