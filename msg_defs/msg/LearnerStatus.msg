# Periodic learner report: back-pressure for the actors and monitoring for people.
builtin_interfaces/Time stamp
string run_id
bool done                     # the step budget is spent: no more updates
uint64 transitions_received   # accepted transitions, all actors
uint64 transitions_rejected
uint64 updates                # gradient steps done
uint64 trained_steps          # env steps the updates so far account for (lockstep bound)
uint64 weights_version        # latest PolicyWeights version published
float64 beta
float32 ext_critic_loss
float32 int_critic_loss
float32 intrinsic_loss
float32 intrinsic_reward_mean
float32 updates_per_second
uint32[] actor_ids            # lockstep: per actor, the last actor_steps the learner processed
uint64[] actor_processed_steps
uint64 transitions_lost       # gaps in an actor's actor_steps sequence
uint8[] auth_tag        # the learner's Ed25519 signature of SHA-256(all other fields) (docs/protocol.md, Keys)
