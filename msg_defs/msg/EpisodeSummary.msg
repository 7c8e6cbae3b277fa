# Published by the sim node when an episode ends.
builtin_interfaces/Time stamp
uint32 actor_id
uint64 episode
uint64 actor_steps      # env steps this actor has taken in total at the end of the episode
float64 episode_return
uint32 length
bool success
uint32 ext_steps        # steps the ext policy acted before the switch (DEXR's prefix length)
bool switched           # whether control passed to int during the episode
float32 truncation_p    # DEXR's truncation probability at the episode's last step
uint8[] auth_tag        # HMAC-SHA256 under this actor's key of all other fields (docs/protocol.md, Keys)
