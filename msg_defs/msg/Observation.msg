# What the sim node sees before a step; the policy node answers with an Action for the same
# (actor_id, episode, step).
builtin_interfaces/Time stamp
uint32 actor_id
uint64 episode          # episode counter of this actor, from 0
uint32 step             # step within the episode, from 0
float32[] observation
uint8[] auth_tag        # HMAC-SHA256 under this actor's key of all other fields (docs/protocol.md, Keys)
