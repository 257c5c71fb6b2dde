"""Figures that say what they plot: the labels written into the PNG are read back, and the
rule (quantity and unit on every shown axis, time in s) finds exactly the faults planted."""

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from roboturb_msgs_py.figure_files import read_axes_labels, unlabelled, write_figure_png  # noqa: E402,E501


def test_labels_round_trip_and_shared_axes_take_their_siblings_label(tmp_path):
    fig, axs = plt.subplots(2, 1, sharex=True)
    axs[0].plot([0, 1], [0, 1])
    axs[0].set(ylabel='position (m)', title='top')
    axs[1].plot([0, 1], [1, 0])
    axs[1].set(xlabel='t (s)', ylabel='velocity (m/s)')
    im = axs[1].imshow([[0, 1], [1, 0]])
    fig.colorbar(im, ax=axs[1], label='force (N)')
    path = write_figure_png(fig, tmp_path / 'a.png')
    axes = read_axes_labels(path)
    assert [a['x'] for a in axes[:2]] == ['t (s)', 't (s)']
    assert axes[0]['title'] == 'top' and axes[2]['colorbar'] and axes[2]['y'] == 'force (N)'
    assert unlabelled(axes) == []


def test_each_planted_fault_is_named():
    fig, axs = plt.subplots(1, 4)
    axs[0].set(xlabel='t (ms)', ylabel='x (m)')         # time not in s
    axs[1].set(xlabel='x (m)', ylabel='force')          # no unit
    axs[2].set(xlabel='x (m)')                          # y missing
    axs[3].axis('off')                                  # nothing to say
    ax3 = fig.add_subplot(2, 2, 4, projection='3d')
    ax3.set(xlabel='x (m)', ylabel='y (m)', zlabel='z')  # 3D: z without unit
    from roboturb_msgs_py.figure_files import axes_labels
    faults = unlabelled(axes_labels(fig))
    plt.close(fig)
    assert len(faults) == 4, faults
    assert 'axis 0' in faults[0] and 'time not in s' in faults[0]
    assert 'axis 1' in faults[1] and "'force' has no unit" in faults[1]
    assert 'axis 2' in faults[2] and 'y label' in faults[2] and 'missing' in faults[2]
    assert 'axis 4' in faults[3] and 'z label' in faults[3]


def test_a_png_not_written_here_is_refused_by_name(tmp_path):
    fig, ax = plt.subplots()
    fig.savefig(tmp_path / 'plain.png')
    plt.close(fig)
    import pytest
    with pytest.raises(ValueError, match='plain.png: no Axes'):
        read_axes_labels(tmp_path / 'plain.png')
