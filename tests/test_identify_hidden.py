"""tsm-identify on 20 hidden rigs (docs/identification.md's check), in a file of its own:
the suite's longest test, so that `make test`'s parallel part runs it beside the rest.
"""

from __future__ import annotations

import re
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
    assert_the_pages_say(result)


def assert_the_pages_say(result: dict) -> None:
    """docs/rig-plant.md's table and prose, and docs/identification.md's noise range, are
    ``result``'s (a check's), as another machine moves them."""
    text = README.read_text()
    shown = _shown_table(text, len(ic.table(result)))
    assert ic.table_differences(shown, result) == [], '\n'.join(ic.table(result))
    fits = {r['draw']: r for r in result['results'] if 'errors' in r}
    poor = sorted(i for i, r in fits.items() if r['poor_fit'])
    assert poor == [7, 15, 32, 38] and '(draw 38)' in text and '(draws 7 and 32)' in text
    assert 'a pretension of 12 N (draw 15)' in text
    words = ' '.join(text.split())
    # The poor fits are the search's: at the drawn values their cost is a good fit's.
    _says(words, 'At the values drawn these four bags cost {}–{}, where the 16 good fits end at {}–{}:',
          *result['poor_cost_at_truth'], *result['cost_good'], percent=False)
    assert result['poor_cost_at_truth'][1] < identify.POOR_FIT, result['poor_cost_at_truth']
    goals = result['goals']
    _says(words, 'finds the tendon stiffness within {} and the pretension within {} on the fits it does not flag',
          goals['tendon.stiffness']['worst_good'], goals['sensors.pretension']['worst_good'])
    _says(words, 'The 16 fits not flagged are within {}.', max(g['worst_good'] for g in goals.values()))
    covers = [result['coverage'][k] for k in ic.GOALS]
    _says(words, 'The 95 % intervals hold the truth in {}–{} of the draws for these five', min(covers), max(covers),
          coverage=True)
    assert f"{result['refused']} of the {result['draws']} draws were refused" in words
    # The prose on the predictions: each figure it names is this run's (as another machine
    # moves it: identify_check.same_figure).
    good = [r for r in fits.values() if not r['poor_fit']]
    medians = sorted(g['median'] for g in result['prediction'].values())
    _says(words, 'medians {}–{};', medians[0], medians[-1])
    worst = {label: g['worst_good'] for label, g in result['prediction'].items()}
    _says(words, "the adaptive law's worst is {} and the PID's {} (goal met), the cascade's {} (draw 6; not met)",
          worst['adaptive backstepping'], worst['PID, latency-tuned'], worst['cascade, latency-tuned'])
    cascade = 'cascade, latency-tuned'
    assert max(good, key=lambda r: abs(r['predicted'][cascade]['error']))['draw'] == 6
    _says(words, "draw 6's cascade is predicted within {},", fits[6]['datasheet_given'][cascade]['error'])
    given = result['prediction_given']
    assert all(g['worst_good'] <= 0.25 for g in given.values()), given
    _says(words, '(the second block: {}, {}, {})', *(g['worst_good'] for g in given.values()))
    fitted = [u.name for u in identify.UNKNOWNS if u.fitted]
    off = max(fitted, key=lambda k: abs(fits[31]['errors'][k]))
    assert off.startswith('motor.'), off
    _says(words, "the fitted values' errors (at most {}, the motor's friction) move it by {}.",
          fits[31]['errors'][off], fits[31]['datasheet_given'][cascade]['error'])
    method = ' '.join((README.parent / 'identification.md').read_text().split())
    for said in (words, method):
        found = re.search(r'comes out ([−+]\d\.\d+) to ([−+]\d\.\d+) counts off', said)
        assert found, 'the noise estimate\'s range is not said'
        shown = [float(x.replace('−', '-')) for x in found.groups()]
        off = result['noise_off']
        assert all(abs(x - y) <= ic.SAME_NOISE for x, y in zip(shown, off)), (shown, off)


def _shown_table(text: str, n: int) -> list[str]:
    """The check's table as the page shows it (its n lines, the indent off)."""
    lines = text.splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith('    ') and 'hidden draws identified' in line)
    return [line[4:] for line in lines[first:first + n]]


def _says(words: str, template: str, *figures: float, percent: bool = True, coverage: bool = False) -> None:
    """The page says ``template`` with these figures (fractions, shown in %, or as they
    are), each as another machine moves it (identify_check.same_figure)."""
    said = ic.figures_said(words, template)
    assert said is not None, f'the page does not say {template!r}'
    run = [abs(e) * 100 if percent else e for e in figures]
    assert all(ic.same_figure(x, y, coverage=coverage) for x, y in zip(said, run)), (template, said, run)
