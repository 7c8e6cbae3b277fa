# One environment step, as the sim node observed it. terminated/truncated keep gymnasium's
# meaning (truncated = time limit: bootstrap through it).
uint8 PHASE_EXT=0
uint8 PHASE_INT=1

builtin_interfaces/Time stamp
uint32 actor_id
uint64 episode
uint32 step
uint64 actor_steps      # env steps this actor has taken in total, this one included
float32[] observation
float32[] action
float64 reward
float32[] next_observation
bool terminated
bool truncated
uint8 phase
uint64 policy_version
float32[] sample        # on-policy (eipo): the action's Gaussian sample before truncation; empty otherwise
uint8[] auth_tag        # HMAC-SHA256 under this actor's key of all other fields (docs/protocol.md, Keys)
