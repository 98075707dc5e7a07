"""The contract's table of who publishes and subscribes what (``hfd_control.contract.TOPICS``,
from which the plant's start-up checks are built) agrees with what each node of the lock-step
graph declares for its ``--help`` (SUBSCRIBES / PUBLISHES), written independently in its module."""
import importlib

import pytest

from hfd_control import contract as c

MODULES = {'trajectory': 'hfd_control.nodes.trajectory',
           'controller': 'hfd_control.nodes.controller',
           'allocator': 'hfd_control.nodes.allocator',
           'saturation': 'hfd_control.nodes.saturation',
           c.PLANT: 'hfd_sim.plant_node'}


@pytest.mark.parametrize('node', sorted(MODULES))
def test_node_declares_the_topics_the_table_gives_it(node):
    module = importlib.import_module(MODULES[node])
    published = {t for t, _ in module.PUBLISHES}
    subscribed = {t for t, _ in module.SUBSCRIBES}
    wants_pub = {name for name, t in c.TOPICS.items() if t.publisher == node}
    wants_sub = {name for name, t in c.TOPICS.items() if node in t.subscribers}
    assert wants_pub <= published, f'{node} publishes {sorted(wants_pub - published)}?'
    assert wants_sub <= subscribed, f'{node} subscribes {sorted(wants_sub - subscribed)}?'
    assert c.TOPIC_DIAGNOSTICS in published
