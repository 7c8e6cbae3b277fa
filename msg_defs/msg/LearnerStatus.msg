# Periodic learner report: back-pressure for the actors and monitoring for people.
builtin_interfaces/Time stamp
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
