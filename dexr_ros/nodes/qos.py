"""QoS profiles of the graph's topics, in one place."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Step protocol (observation/action): reliable, a small queue; lost messages are re-sent.
STEP = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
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
