"""Long records in bounded memory: the blocked DFT equals numpy's, the sample file keeps all."""

import numpy as np
import pytest
from suspension_sim.evaluation import long_records, scores, weighting
from suspension_sim.evaluation.long_records import rfft_blocks, SampleFile


def joined(samples, **options) -> np.ndarray:
    blocks = list(rfft_blocks(samples, **options))
    assert [first for first, _ in blocks] == [i * (options.get('block') or
                                                   long_records.BLOCK)
                                              for i in range(len(blocks))]
    return np.concatenate([bins for _, bins in blocks])


@pytest.mark.parametrize('n', [1, 2, 63, 64, 1000, 1009, 4096, 4099])
@pytest.mark.parametrize('block', [64, 127])
def test_the_blocked_transform_equals_numpy_s(n, block):
    x = np.random.default_rng(n).normal(size=n) + 3.0
    expected = np.fft.rfft(x)
    found = joined(x, block=block)
    assert found.shape == expected.shape
    assert np.max(np.abs(found - expected)) <= 1e-13 * np.max(np.abs(expected))


def test_the_first_bins_alone_are_the_same_bins():
    x = np.random.default_rng(1).normal(size=5003)
    assert np.array_equal(joined(x, block=100, bins=250), joined(x, block=100)[:250])


def test_a_record_too_long_or_empty_is_refused(monkeypatch):
    with pytest.raises(ValueError, match='0 samples'):
        next(rfft_blocks(np.zeros(0)))
    monkeypatch.setattr(long_records, 'MAX_SAMPLES', 10)
    with pytest.raises(ValueError, match='10 samples cannot be transformed'):
        next(rfft_blocks(np.zeros(10)))


def test_the_sample_file_gives_back_what_was_appended(tmp_path):
    values = np.random.default_rng(2).normal(size=1000)
    samples = SampleFile(str(tmp_path))
    for start in range(0, 1000, 300):
        samples.append(values[start:start + 300])
    assert len(samples) == 1000
    assert np.array_equal(np.asarray(samples), values)
    span = samples[100:700]
    assert len(span) == 600 and np.array_equal(span.read(), values[100:700])
    assert np.array_equal(span[50:60].read(), values[150:160])
    assert np.array_equal(span.read(590, 700), values[690:700])
    assert len(samples[900:2000]) == 100 and len(samples[700:100]) == 0
    assert np.array_equal(joined(span, block=64), joined(values[100:700], block=64))
    with pytest.raises(TypeError, match='by spans'):
        samples[::2]
    with pytest.raises(ValueError, match='cannot be appended'):
        span.append(values)
    samples.close()


@pytest.mark.parametrize('n', [6000, 6001])
def test_a_long_record_s_scores_equal_numpy_s(monkeypatch, n):
    # Even and odd n: the Nyquist bin counts once, with its real part, as irfft takes it.
    fs = 1000.0
    t = np.arange(n) / fs
    x = np.sin(2 * np.pi * 3.1 * t) + np.random.default_rng(n).normal(size=n) + 0.5
    whole_rms = weighting.wk_rms(x, fs)
    whole_f, whole_magnitude = scores.acceleration_spectrum(x, fs, 10.0)
    all_f, all_magnitude = scores.acceleration_spectrum(x, fs, None)
    monkeypatch.setattr(long_records, 'LONG_RECORD', 1000)
    monkeypatch.setattr(long_records, 'BLOCK', 512)
    assert long_records.is_long(x)
    assert abs(weighting.wk_rms(x, fs) - whole_rms) <= 1e-12 * whole_rms
    on_disk = SampleFile()
    on_disk.append(x)
    assert abs(weighting.wk_rms(on_disk, fs) - whole_rms) <= 1e-12 * whole_rms
    for signal in (x, on_disk):
        f, magnitude = scores.acceleration_spectrum(signal, fs, 10.0)
        assert np.array_equal(f, whole_f)
        assert np.allclose(magnitude, whole_magnitude, rtol=0, atol=1e-13)
    f, magnitude = scores.acceleration_spectrum(on_disk, fs, None)
    assert np.array_equal(f, all_f) and np.allclose(magnitude, all_magnitude, atol=1e-13)
    on_disk.close()


def test_a_prime_length_past_long_record_has_numpy_s_rms():
    # Longer than LONG_RECORD, so the blocked transform with the default blocks; a prime
    # number of samples, numpy's worst case (Bluestein), whose rms it still computes whole.
    n = long_records.LONG_RECORD + 7
    assert all(n % k for k in range(2, int(n ** 0.5) + 1))
    fs = 1000.0
    x = np.random.default_rng(3).normal(size=n)
    assert long_records.is_long(x)
    blocked = weighting.wk_rms(x, fs)
    y = weighting.wk_weighted(x, fs)
    assert abs(blocked - float(np.sqrt(np.mean(y * y)))) <= 1e-12 * blocked
