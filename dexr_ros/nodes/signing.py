"""The nodes' side of the run's signatures (security/auth.py): a node's keyring from its
key_dir parameter, publishers that sign, subscriptions that check."""
from ..security.auth import AuthError, Keyring


def node_signer(node, role, actor_ids=()):
    """A node's Keyring from its `key_dir` parameter ('' = unauthenticated)."""
    from .params import str_param
    path = str_param(node, 'key_dir', '', "this run's key directory (<run dir>/keys: see "
                     'docs/protocol.md); empty: no authentication')
    if not path:
        node.get_logger().warning('no key_dir: messages are neither signed nor checked, so '
                                  'anyone on this ROS domain can inject them')
        return Keyring()
    try:
        return Keyring.from_dir(path, role, actor_ids)
    except AuthError as e:
        raise ValueError(str(e)) from None


class SignedPublisher:
    """A publisher whose every message is signed first."""

    def __init__(self, publisher, signer):
        self.publisher, self.signer = publisher, signer

    def publish(self, msg):
        self.publisher.publish(self.signer.sign(msg))

    def get_subscription_count(self):
        return self.publisher.get_subscription_count()


def checked(signer, reject, what, callback):
    """A subscription callback that refuses (and counts) messages without a valid tag, and
    replays."""
    def on_message(msg):
        try:
            signer.check(msg)
        except AuthError as e:
            return reject(what, str(e))
        return callback(msg)
    return on_message
