"""tsm-identify on 20 hidden rigs (docs/identification.md's check), in a file of its own:
the suite's longest test, so that `make test`'s parallel part runs it beside the rest.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tsm_tools.studies import identify, identify_check as ic

README = Path(__file__).resolve().parents[1] / 'docs' / 'rig-plant.md'     # the README's identification page


@pytest.mark.slow
def test_hidden_draws_are_identified_and_predict_closed_loop_runs():
    """docs/identification.md's check: 20 plants drawn from the documented ranges, identified
    from their bags alone. The five goal parameters within 10 % (median) on all, and within
    25 % on every fit the tool does not flag as poor; the median MSE predictions within
    25 %, and every one of them there with the motor's two datasheet values given; the
    README's table and the figures and draws its text names are this run's."""
    result = ic.check(20, workers=2)
    assert result['identified'] == 20
    assert all('the joint moved' in r['refused'] for r in result['results'] if 'refused' in r)
    for name, g in result['goals'].items():
        assert g['median'] <= 0.10 and g['worst_good'] <= 0.25, (name, g)
    for label, g in result['prediction'].items():
        assert g['median'] <= 0.25, (label, g)
    text = README.read_text()
    table = '\n'.join('    ' + line for line in ic.table(result))
    assert table in text, table
    fits = {r['draw']: r for r in result['results'] if 'errors' in r}
    poor = sorted(i for i, r in fits.items() if r['poor_fit'])
    assert poor == [7, 15, 21, 32, 38] and '(draws 21 and 38)' in text and '(draws 7 and 32)' in text
    assert 'a pretension of 12 N (draw 15)' in text
    words = ' '.join(text.split())
    assert f"{result['refused']} of the {result['draws']} draws were refused" in words

    def pct(x: float) -> str:
        return f'{abs(x):.1%}'.replace('%', ' %')
    # The prose on the predictions: each figure it names is this run's.
    good = [r for r in fits.values() if not r['poor_fit']]
    medians = sorted(g['median'] for g in result['prediction'].values())
    assert f'medians {pct(medians[0])[:-2]}–{pct(medians[-1])}' in words
    worst = {label: g['worst_good'] for label, g in result['prediction'].items()}
    assert (f"the adaptive law's worst is {pct(worst['adaptive backstepping'])} and the PID's "
            f"{pct(worst['PID, latency-tuned'])} (goal met), the cascade's {pct(worst['cascade, latency-tuned'])} "
            f"(draw 6; not met)") in words
    cascade = 'cascade, latency-tuned'
    assert max(good, key=lambda r: abs(r['predicted'][cascade]['error']))['draw'] == 6
    assert f"draw 6's cascade is predicted within {pct(fits[6]['datasheet_given'][cascade]['error'])}" in words
    given = result['prediction_given']
    assert all(g['worst_good'] <= 0.25 for g in given.values()), given
    assert '(the second block: ' + ', '.join(pct(g['worst_good']) for g in given.values()) + ')' in words
    fitted = [u.name for u in identify.UNKNOWNS if u.fitted]
    off = max(fitted, key=lambda k: abs(fits[31]['errors'][k]))
    moved = pct(fits[31]['datasheet_given'][cascade]['error'])
    assert off.startswith('motor.') and (f"the fitted values' errors (at most {pct(fits[31]['errors'][off])}, the "
                                         f"motor's friction) move it by {moved}") in words
    lo, hi = (f'{x:+.3f}'.replace('-', '−') for x in result['noise_off'])
    method = ' '.join((README.parent / 'identification.md').read_text().split())
    assert f'comes out {lo} to {hi} counts off the draw' in words and f'comes out {lo} to {hi} counts off' in method
