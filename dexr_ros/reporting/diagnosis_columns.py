"""How pages and rules name a maze diagnosis's configurations and columns (config_key,
COLUMN_IDS): shared by the page's references (diagnosis_page) and the remedy study's rule."""
from .maze_diagnosis import SUMMARY_COLUMNS

COLUMN_IDS = {
    'coverage': 'coverage', 'goal_rewards': 'goal rewards', 'success': 'final success',
    'ext_coverage': 'ext coverage',
    'explorer_coverage': 'explorer coverage', 'at_bounds': 'explorer at bounds',
    'near_wall': 'explorer near a wall', 'saturated': 'explorer actor saturated',
    'preact': 'explorer max pre-tanh (median)', 'dqda': 'explorer dQ/da (median)',
    'ext_preact': 'ext max pre-tanh (median)', 'ext_dqda': 'ext dQ/da (median)',
    'one_direction': 'explorer one direction', 'slope': 'explorer tanh slope (median)',
    'spread': 'explorer action spread', 'late_new_cells': 'explorer late new cells',
    'corr_speed': 'corr(b, speed)', 'wall_ratio': 'b near walls / away',
    'q_ratio': 'int Q / realised', 'ext_q': 'ext Q', 'twin_bias': 'ext twin bias',
}

def config_key(r):
    """How a page names a configuration of the diagnosis."""
    if r['algorithm'] == 'td3':
        key = 'td3'
    else:
        key = f"{r['algorithm']}-{r['intrinsic']}-b{r['beta']:g}"
        if r.get('target') == 'delta':
            key += '-delta'
    if r.get('int_reward_scale', 1.0) != 1.0:
        key += f"-x{r['int_reward_scale']:g}"
    if r.get('actor'):
        key += f"-{r['actor']}"
    return key


def column(column):
    try:
        name = COLUMN_IDS[column]
    except KeyError:
        raise ValueError(f'unknown diagnosis column {column!r}; choose from '
                         f'{sorted(COLUMN_IDS)}') from None
    return next(c for c in SUMMARY_COLUMNS if c[0] == name)
