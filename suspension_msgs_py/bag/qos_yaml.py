"""YAML as rosbag2 writes it: offered QoS profiles and the metadata document."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

from suspension_msgs_py.bag.layout import BagError
import yaml

#: RMW_DURATION_INFINITE as rosbag2 writes it in offered QoS profiles.
INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}


def qos_profiles_yaml(profiles: Sequence[Mapping[str, Any]]) -> str:
    """
    Return the ``offered_qos_profiles`` text of a channel: a YAML list of rosbag2 profiles.

    Each profile has ``history``, ``depth``, ``reliability``, ``durability``, ``deadline``,
    ``lifespan``, ``liveliness``, ``liveliness_lease_duration`` (``{sec, nsec}``) and
    ``avoid_ros_namespace_conventions``; policies by their rmw names (``keep_last``,
    ``reliable``, ``transient_local``, ``automatic``, ...), as in metadata version 9.
    """
    return dump_yaml([dict(p) for p in profiles])


def parse_qos_profiles(text: str) -> list[dict]:
    """Return the profiles of an ``offered_qos_profiles`` text ([] for an empty one)."""
    if not text or not text.strip():
        return []
    try:
        profiles = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise BagError(f'offered_qos_profiles is not valid YAML ({exc.problem})') from None
    if not isinstance(profiles, list):
        raise BagError('offered_qos_profiles is not a list of profiles')
    return profiles


class _PlainDumper(yaml.SafeDumper):
    """
    Block-style YAML without anchors and aliases.

    The three equal QoS durations would otherwise be written once and referenced, which
    some readers do not expect.
    """

    def ignore_aliases(self, data) -> bool:
        return True


def dump_yaml(document: Any) -> str:
    """``document`` as block-style YAML in key order, without aliases."""
    return yaml.dump(document, Dumper=_PlainDumper, sort_keys=False, default_flow_style=False)
