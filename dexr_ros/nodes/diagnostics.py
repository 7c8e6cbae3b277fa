"""Node state on /diagnostics as diagnostic_msgs/DiagnosticArray (the ROS convention that
rqt_robot_monitor and the diagnostic aggregator read), once a second.

Each node gives a dict of values; refusals appear per kind ("refused <what>: <reason without
its numbers>", a bounded set) with their count and latest example, and
the level is WARN for a period in which a new refusal arrived, OK otherwise.
"""
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

TOPIC = '/diagnostics'


class Diagnostics:
    def __init__(self, node, values, reject, period=1.0):
        """values(): dict of what to report; reject: the node's RejectCounter."""
        self.node, self.values, self.reject = node, values, reject
        self.pub = node.create_publisher(DiagnosticArray, TOPIC, 10)
        self.seen_refusals = 0
        node.create_timer(period, self.publish)

    def status(self):
        values = dict(self.values())
        values['refused'] = self.reject.total
        for kind, count in sorted(self.reject.counts.items()):
            values[f'refused {kind}'] = count
            values[f'refused {kind} (latest)'] = self.reject.last.get(kind, '')
        fresh = self.reject.total > self.seen_refusals
        self.seen_refusals = self.reject.total
        return DiagnosticStatus(
            level=DiagnosticStatus.WARN if fresh else DiagnosticStatus.OK,
            name=f'dexr_ros: {self.node.get_fully_qualified_name()}',
            hardware_id=self.node.get_fully_qualified_name(),
            message='refusing some input' if fresh else 'ok',
            values=[KeyValue(key=k, value=f'{v:g}' if isinstance(v, float) else str(v))
                    for k, v in values.items()])

    def publish(self):
        msg = DiagnosticArray(status=[self.status()])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(msg)
