"""The one sampled-bag reader (hfd_control.runs.samples.read_samples, issue 20) on a real MCAP
bag written by the package's writer with the nodes' codecs: values land in the row of their
sample ``k = stamp / dt``, messages off the grid or outside the run are skipped, a sample given
twice or a required topic missing is refused, and a message the codec refuses goes to the
fallback (or is refused without one)."""
import numpy as np
import pytest

from hfd_control import contract as c
from hfd_control.bag.errors import BagReadError
from hfd_control.bag.reader import BagReader
from hfd_control.bag.writer import BagWriter
from hfd_control.runs.samples import Signal, read_samples

DT_NS = 1_000_000          # 1 kHz
N = 4
SIGNALS = {c.TOPIC_FORCE_CMD: Signal(c.CODECS[c.TOPIC_FORCE_CMD], 'u')}


def _bag(path, stamps):
    w = BagWriter(path)
    w.add_topic(c.TOPIC_FORCE_CMD, c.CONTRACT_TOPICS[c.TOPIC_FORCE_CMD])
    for i, t_ns in enumerate(stamps):
        w.write(c.TOPIC_FORCE_CMD, c.FORCE.encode(t_ns, float(t_ns), -float(t_ns)), t_ns, t_ns,
                i + 1)
    w.close()
    return path


def _read(path, **kw):
    arrays = {'u': np.full((N, 2), np.nan)}
    with BagReader(path) as bag:
        got = read_samples(bag, path, N, DT_NS, SIGNALS, arrays, [c.TOPIC_FORCE_CMD], **kw)
    return arrays['u'], got


def test_values_land_in_their_sample_and_off_grid_ones_are_skipped(tmp_path):
    # k = 0..3, plus a stamp half a sample off (k 1.5) and one after the run (k 4)
    stamps = [0, DT_NS, 3 * DT_NS // 2, 2 * DT_NS, 3 * DT_NS, 4 * DT_NS]
    u, got = _read(_bag(tmp_path / 'b', stamps), times_of=c.TOPIC_FORCE_CMD)
    np.testing.assert_array_equal(u[:, 0], [0.0, 1e6, 2e6, 3e6])       # u1 = stamp [ns]
    np.testing.assert_array_equal(u[:, 1], [-0.0, -1e6, -2e6, -3e6])
    assert got.counts[c.TOPIC_FORCE_CMD].tolist() == [1, 1, 1, 1]
    assert got.times == [0, DT_NS, 2 * DT_NS, 3 * DT_NS]


def test_a_sample_twice_or_missing_is_refused(tmp_path):
    with pytest.raises(BagReadError, match='has 2 message.* for sample 1'):
        _read(_bag(tmp_path / 'twice', [0, DT_NS, DT_NS, 2 * DT_NS, 3 * DT_NS]))
    with pytest.raises(BagReadError, match='has 0 message.* for sample 3'):
        _read(_bag(tmp_path / 'short', [0, DT_NS, 2 * DT_NS]))


def test_a_required_topic_missing_is_refused(tmp_path):
    path = _bag(tmp_path / 'b', [0])
    with BagReader(path) as bag, pytest.raises(BagReadError, match='/hfd/reference.*not in'):
        read_samples(bag, path, N, DT_NS, SIGNALS, {'u': np.full((N, 2), np.nan)},
                     [c.TOPIC_REFERENCE])


def test_a_message_the_codec_refuses_goes_to_the_fallback_or_is_refused(tmp_path):
    path = _bag(tmp_path / 'b', [k * DT_NS for k in range(N)])
    # a codec of other channel names refuses every message of the bag
    other = {c.TOPIC_FORCE_CMD: Signal(c.JointStateCodec(['a', 'b'], n_effort=2), 'u')}
    arrays = {'u': np.full((N, 2), np.nan)}
    with BagReader(path) as bag, pytest.raises(BagReadError, match='for the channels'):
        read_samples(bag, path, N, DT_NS, other, arrays, [c.TOPIC_FORCE_CMD])
    with BagReader(path) as bag:
        read_samples(bag, path, N, DT_NS, other, arrays, [c.TOPIC_FORCE_CMD],
                     fallback=lambda raw: (raw.log_time, [7.0, 8.0]))
    assert arrays['u'].tolist() == [[7.0, 8.0]] * N
