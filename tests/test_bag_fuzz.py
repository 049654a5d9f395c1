"""
Damaged bags: a seeded, bounded fuzz of every command that reads a bag.

Eight damaged copies of the reference bags (``tests/bagfuzz.py``: flipped bits, cuts,
zeroed and spliced runs, a wrong schema text) through the reader, ``score``, ``score
--salvage``, ``bag info``, ``bag repair``, ``plot`` and the player. No traceback, no
hang, no changed score that does not say it is partial, no error of more than one line.
``benchmarks/fuzz_bags.py`` runs the same fuzzer longer (docs/reliability.md).
"""

import json
import shutil

import bagfuzz
import pytest
from suspension_msgs_py.bag import BagError, BagReader
from suspension_sim.app import cli

pytestmark = pytest.mark.faults
#: benchmarks/fuzz_bags.py runs ten times as many cases from the same seed.
CASES, SEED = 8, 28


def test_damaged_bags_end_in_one_line_or_an_honest_partial_result(tmp_path):
    result = bagfuzz.run(CASES, SEED, tmp_path, timeout=60.0)
    assert result['failures'] == [], bagfuzz.table(result)
    counts = result['counts']
    assert set(result['kinds']) == set(bagfuzz.KINDS)
    # The fuzz damaged something: the strict scorer refused bags the salvage scored.
    assert counts['score']['error'] >= 3 and counts['score --salvage']['ok'] >= 3
    assert counts['plot'].total() == 2 and counts['player'].total() == 2


def _damage_one_chunk(bag, number):
    """Flip one bit in the middle of chunk ``number``; return its index entry."""
    mcap = next(bag.glob('*.mcap'))
    chunk = BagReader(bag)._files[0].chunk_indexes[number]
    data = bytearray(mcap.read_bytes())
    data[chunk.chunk_start_offset + chunk.chunk_length // 2] ^= 0x10
    mcap.write_bytes(bytes(data))
    return chunk


def test_one_corrupt_chunk_in_the_middle_score_flags_the_gap_repair_keeps_both_sides(
        tmp_path, capsys):
    bag = tmp_path / 'bag'
    shutil.copytree(bagfuzz.BAGS['bump_tdannc'], bag)
    intact = BagReader(bag)._files[0]
    intact_count = BagReader(bag).count()
    chunks = intact.chunk_indexes
    chunk = _damage_one_chunk(bag, 4)           # log time 0.62..0.88 s, inside 0..1 s
    assert 0 < chunk.message_start_time < 1e9 and len(chunks) > 8
    # Strict: one line naming the file, the byte offset and chunk, and what to do.
    assert cli.main(['score', str(bag)]) == 2
    err = capsys.readouterr().err.strip()
    assert '\n' not in err and f'byte {chunk.chunk_start_offset}: chunk 4 (log time' in err
    assert 'suspension bag repair' in err and '--salvage' in err
    with pytest.raises(BagError, match='chunk 4'):
        list(BagReader(bag).messages())
    # Salvaged: the gap is named, the window's samples counted, the stretch scored.
    assert cli.main(['score', '--salvage', '--json', str(bag)]) == 0
    (document,) = json.loads(capsys.readouterr().out)
    partial = document['partial']
    (gap,) = partial['missing']
    assert gap[0] <= chunk.message_start_time / 1e9 + 0.01
    assert gap[1] >= chunk.message_end_time / 1e9 - 0.01
    assert partial['expected'] == 1001 and partial['samples'] < 1001
    assert partial['fraction'] == partial['samples'] / 1001
    assert partial['scored'][1] < gap[0] or partial['scored'][0] > gap[1]
    assert not document['coverage']['complete'] and len(partial['damage']) == 1
    assert cli.main(['score', '--salvage', str(bag)]) == 0
    assert 'PARTIAL: scored' in capsys.readouterr().out
    # Repair keeps every chunk on both sides of the damaged one.
    before = sorted((intact.channels[m.channel_id].topic, m.log_time, m.data)
                    for i, c in enumerate(chunks) if i != 4 for m in _messages_of(intact, c))
    assert before and len(before) < intact_count
    assert cli.main(['bag', 'repair', str(bag)]) == 0
    out = capsys.readouterr().out
    assert 'dropped: ' in out and 'chunk 4' in out
    repaired = BagReader(bag)
    assert repaired.verify() == []
    assert sorted((m.topic, m.log_time_ns, m.data) for m in repaired.messages()) == before
    assert (bag / (next(bag.glob('*.mcap')).name + '.orig')).exists()
    # The repaired bag still has its gap: refused strictly, flagged when salvaged.
    assert cli.main(['score', str(bag)]) == 2
    assert 'missing between others' in capsys.readouterr().err
    assert cli.main(['score', '--salvage', '--json', str(bag)]) == 0
    assert json.loads(capsys.readouterr().out)[0]['partial']['missing'] == [gap]


def _messages_of(mcap_file, chunk):
    from mcap.records import Message
    from suspension_msgs_py.bag.integrity import read_indexed_chunk

    with open(mcap_file.path, 'rb') as stream:
        records = read_indexed_chunk(stream, 0, chunk, mcap_file.size, mcap_file.channels)
    return [r for r in records if isinstance(r, Message)]


def test_a_damaged_message_index_is_found_by_the_data_section_crc(tmp_path, capsys):
    # Outside every chunk: only the data section's CRC (which BagWriter writes) covers it.
    bag = tmp_path / 'bag'
    bagfuzz.rewrite(bagfuzz.BAGS['bump_tdannc'], bag)
    reader = BagReader(bag)
    mcap_file = reader._files[0]
    assert mcap_file.data_section is not None and reader.verify() == []
    chunk = mcap_file.chunk_indexes[5]
    index_at = min(chunk.message_index_offsets.values())
    mcap = next(bag.glob('*.mcap'))
    data = bytearray(mcap.read_bytes())
    data[index_at + 9 + 6 + 3] ^= 0x01      # a log time of its first entry
    mcap.write_bytes(bytes(data))
    assert cli.main(['score', str(bag)]) == 2
    err = capsys.readouterr().err.strip()
    assert '\n' not in err and 'fails its CRC, yet every chunk passes its own' in err
    assert cli.main(['score', '--salvage', '--json', str(bag)]) == 0
    (document,) = json.loads(capsys.readouterr().out)
    assert document['coverage']['complete'] and len(document['partial']['damage']) == 1
    assert cli.main(['score', '--json', str(bagfuzz.BAGS['bump_tdannc'])]) == 0
    assert json.loads(capsys.readouterr().out)[0]['scores'] == document['scores']
    assert cli.main(['bag', 'info', str(bag)]) == 2
    assert 'fails its CRC' in capsys.readouterr().err
