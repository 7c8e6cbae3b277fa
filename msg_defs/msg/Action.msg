# The policy node's answer to one Observation.
uint8 PHASE_EXT=0       # the exploitation policy acted (DEXR's first phase; td3/exp's one actor)
uint8 PHASE_INT=1       # the exploration policy acted (DEXR's second phase; DeRL always)

builtin_interfaces/Time stamp
uint32 actor_id
uint64 episode
uint32 step
float32[] action
uint8 phase
uint64 policy_version   # version of the PolicyWeights the acting actor was loaded from (0: initial)
float32 truncation_p    # DEXR's truncation probability in force for this step (the run's schedule)
float32[] sample        # on-policy (eipo): the Gaussian sample before truncation to the bounds; empty otherwise
uint8[] auth_tag        # HMAC-SHA256 under this actor's key of all other fields (docs/protocol.md, Keys)
