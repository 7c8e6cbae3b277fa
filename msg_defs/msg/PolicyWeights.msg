# Versioned actor weights as flat float32 plus a manifest. Never pickled: the receiver checks
# names, shapes, total size and the checksum against its own network before loading.
builtin_interfaces/Time stamp
uint64 version          # strictly increasing per learner run
uint64 learner_updates  # gradient updates done when these weights were taken
string run_id           # identifies the learner run, so a restarted learner is recognised
string[] names          # tensor names in order, e.g. "ext/net.0.weight"
uint32[] ranks          # number of dimensions of each tensor
uint32[] dims           # all tensors' shapes, concatenated
float32[] data          # all tensors, flattened in C order and concatenated
string checksum         # sha256 hex digest of the manifest and data (dexr_ros.core.serialization)
uint8[] auth_tag        # the learner's Ed25519 signature of SHA-256(all other fields) (docs/protocol.md, Keys)
