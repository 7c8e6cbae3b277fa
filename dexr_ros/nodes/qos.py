"""QoS profiles of the graph's topics, in one place."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Step protocol (observation/action): reliable; lost messages are re-sent. The sim and policy
# exchange one message at a time, so the depth is for a slow third reader: a recorder that a
# loaded host stalls for a second (depth 10 lost ~10% of a bag's actions so, on 2 busy cores).
STEP = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                  history=HistoryPolicy.KEEP_LAST)
# Transitions: reliable with room for every actor's lockstep lag.
TRANSITION = QoSProfile(depth=256, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST)
# Weights: the latest version only, kept for late joiners (a restarted policy gets it at once).
WEIGHTS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     history=HistoryPolicy.KEEP_LAST)
# Learner status: the latest matters (back-pressure), kept for late joiners.
STATUS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL,
                    history=HistoryPolicy.KEEP_LAST)
# Episode summaries and evaluations: reliable, for logging.
EVENTS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE,
                    history=HistoryPolicy.KEEP_LAST)
