# Deterministic rollouts of the exploitation (ext) actor during training.
builtin_interfaces/Time stamp
uint64 env_steps        # training env steps when the evaluation ran
uint64 policy_version
uint32 episodes
float64 mean_return
float64 std_return
float64 success_rate
float64 mean_length
uint8[] auth_tag        # the learner's Ed25519 signature of SHA-256(all other fields) (docs/protocol.md, Keys)
