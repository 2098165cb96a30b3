"""docs/validation_fidelity.py: the "Transient spectra and start state" section, generated on its own."""

import pytest

from docs.validation_fidelity import section_transient_and_start, start_state, transient_spectra


@pytest.mark.slow
def test_section_shows_before_and_after_against_the_truth(tmp_path):
    text = section_transient_and_start(tmp_path, record_s=0.1)
    assert text.startswith("## Transient spectra and start state")
    assert "### Spectra of the impact test" in text and "### Start state of a run" in text
    assert (tmp_path / "transient_spectra.png").stat().st_size > 0 and (tmp_path / "start_state.png").stat().st_size
    table_rows = [line for line in text.splitlines() if line.startswith("| ")]
    assert all(line.count("|") - line.count("\\|") == table_rows[0].count("|") for line in table_rows[:6])


def test_numbers_of_the_section():
    _, spectra = transient_spectra(None)
    assert spectra["force_100_after"] == pytest.approx(spectra["force_100_exact"], rel=0.01)
    assert spectra["force_100_before"] < 1e-4 * spectra["force_100_exact"]  # what the Hann route reported
    assert spectra["acc_peak_after_hz"] == pytest.approx(spectra["acc_peak_exact_hz"], rel=0.01)
    assert spectra["acc_peak_before_hz"] < 0.1 * spectra["acc_peak_exact_hz"]
    _, start = start_state(None, record_s=0.05)
    assert start["dev_moving"] < 0.01 < 0.03 < start["dev_rest"]
    assert start["max_moving_kN"] == pytest.approx(start["max_settled_kN"], rel=0.01)
