"""report.png as rasters: points where they are, dense and high points dark, moving red."""

import numpy as np
import pytest

from staticmap.pipeline.picture import plot_raster_panels, raster_image


def street(seed=0):
    """Ground (z 0, sparse) over 40 x 40 m, a dense wall at x = 30 m (z 0-5), a car at 10, 10."""
    rng = np.random.default_rng(seed)
    ground = np.c_[rng.uniform(0, 40, (20000, 2)), np.zeros(20000)]
    wall = np.c_[np.full(20000, 30.05), rng.uniform(0, 40, 20000), rng.uniform(0, 5, 20000)]
    car = np.c_[rng.uniform(9, 11, (3000, 2)), rng.uniform(0, 1.5, 3000)]
    points = np.concatenate([ground, wall, car]).astype(np.float32)
    return points, np.r_[np.zeros(40000, bool), np.ones(3000, bool)]


def test_the_raster_puts_dark_walls_pale_ground_and_red_movers_where_they_are():
    points, moving = street()
    image = raster_image(points, moving, ((0, 40), (0, 40)), (400, 400))  # 0.1 m pixels
    assert image.shape == (400, 400, 3) and image.min() >= 0 and image.max() <= 1
    brightness = image.mean(axis=2)
    wall = brightness[:, 300]
    assert wall.mean() < 0.6  # 50 points a pixel: dark
    ground = np.delete(brightness, [299, 300, 301], axis=1)[200:, :]  # no car up there
    assert 0.9 < ground.mean() < 1.0 and ground.min() < 0.99  # pale dots on white
    car = image[90:110, 90:110]
    assert (car[..., 0] > car[..., 1] + 0.3).mean() > 0.9  # red where the car is
    red = image[..., 0] > image[..., 1] + 0.3
    assert not red[150:, :].any() and not red[:, 150:].any()  # and nowhere else
    static = raster_image(points[~moving], None, ((0, 40), (0, 40)), (400, 400))
    assert (static[90:110, 90:110] > 0.9).all()  # the clean map: ground only under the car


def test_more_points_in_a_pixel_cover_it_more():
    points = np.repeat(np.array([[0.5, 0.5, 0.0], [1.5, 0.5, 0.0]], np.float32), [1, 10], 0)
    points[:, 2] = [1.0] * 11  # all at one height: one colour
    image = raster_image(points, None, ((0, 2), (0, 1)), (2, 1)).mean(axis=2)[0]
    assert 1.0 > image[0] > image[1]


def test_the_picture_is_written_for_panels_with_and_without_points(tmp_path):
    points, moving = street()
    trajectory = np.c_[np.linspace(0, 40, 20), np.full(20, 20.0), np.zeros(20)]
    empty = np.zeros((0, 3), np.float32)
    path = plot_raster_panels(
        [
            {
                "points": points,
                "moving": moving,
                "trajectory": trajectory,
                "title": "raw",
                "moving_name": "removed",
            },
            {"points": empty, "moving": None, "title": "empty"},
        ],
        tmp_path / "report.png",
    )
    assert path.stat().st_size > 10_000 and not list(tmp_path.glob(".*"))


def test_cover_changes_only_touched_pixels_as_the_whole_image_formula():
    """Covering only the pixels with markers gives the formula over every pixel exactly."""
    from staticmap.pipeline.picture import _cover

    rng = np.random.default_rng(3)
    image = rng.random((5000, 3))
    pixel = rng.integers(0, 5000, 800) ** 2 % 5000  # a few pixels, some many times
    colour = rng.random((800, 3))
    count = np.bincount(pixel, minlength=5000)
    mean = (
        np.stack(
            [np.bincount(pixel, weights=colour[:, c], minlength=5000) for c in range(3)], axis=1
        )
        / np.maximum(count, 1)[:, None]
    )
    alpha = (1.0 - (1.0 - 0.17) ** count)[:, None]
    expected = image * (1.0 - alpha) + mean * alpha
    covered = _cover(image.copy(), pixel, colour, 0.17)
    np.testing.assert_array_equal(covered, expected)
    assert (covered != image).any(axis=1).sum() == len(np.unique(pixel))


def _outside(figure) -> list[str]:
    """The drawn texts (titles, axis labels, tick labels, legends) that reach past the figure."""
    figure.canvas.draw()
    renderer = figure.canvas.get_renderer()
    width, height = figure.bbox.width, figure.bbox.height
    outside = []
    for axis in figure.axes:
        (x0, x1), (y0, y1) = sorted(axis.get_xlim()), sorted(axis.get_ylim())
        ticks = [t.label1 for t in axis.xaxis.get_major_ticks() if x0 <= t.get_loc() <= x1]
        ticks += [t.label1 for t in axis.yaxis.get_major_ticks() if y0 <= t.get_loc() <= y1]
        texts = [axis.title, axis.xaxis.label, axis.yaxis.label, *ticks]
        boxes = [
            (text.get_text(), text.get_window_extent(renderer))
            for text in texts
            if text.get_visible() and text.get_text()
        ]
        boxes.append(("axes and everything drawn with it", axis.get_tightbbox(renderer)))
        for name, box in boxes:
            if box.x0 < -0.5 or box.y0 < -0.5 or box.x1 > width + 0.5 or box.y1 > height + 0.5:
                outside.append(f"{name!r} at {box.bounds}")
    return outside


def _shaped(points, trajectory, scale):
    return points * np.float32([*scale, 1]), trajectory * np.array([*scale, 1])


@pytest.mark.slow
def test_every_text_of_the_report_picture_is_inside_it_whatever_the_map_shape():
    """The demo's map (wider than tall, a four-line title on the right) used to lose the
    right title's first line and both x labels: the layout came before the equal aspect."""
    import matplotlib.pyplot as plt

    from staticmap.pipeline.picture import raster_figure

    points, moving = street()
    points, moving = points[::8], moving[::8]  # the layout is the test, not the raster
    trajectory = np.c_[np.linspace(0, 40, 20), np.full(20, 20.0), np.zeros(20)]
    demo_title = (
        "static map (1,576,090 points)\nremoved by MOS only 6,613, free space only "
        "8,745, both 75,350\nkept by the guard against MOS 158\nheld-out rays "
        "(6 scans) see through 1 kept of 68,387 raw"
    )
    shapes = {
        "demo": (4.8, 3.6),
        "square": (1, 1),
        "tall": (0.1, 5),
        "wide": (20, 0.05),
        "tiny": (0.001, 0.001),
        "kilometres": (100, 60),
    }
    for name, scale in shapes.items():
        shaped, path = _shaped(points, trajectory, scale)
        figure = raster_figure(
            [
                {
                    "points": shaped,
                    "moving": moving,
                    "trajectory": path,
                    "title": "raw map (1,666,798 points)",
                    "moving_name": "removed points, drawn",
                },
                {
                    "points": shaped[~moving],
                    "moving": None,
                    "trajectory": path,
                    "title": demo_title,
                },
            ]
        )
        try:
            assert _outside(figure) == [], name
            for axis in figure.axes:  # one metre per metre across the whole box
                box = axis.get_window_extent()
                (x0, x1), (y0, y1) = axis.get_xlim(), axis.get_ylim()
                assert np.isclose((x1 - x0) / box.width, (y1 - y0) / box.height, rtol=0.02)
        finally:
            plt.close(figure)


def test_the_picture_keeps_the_points_inside_their_panel():
    import matplotlib.pyplot as plt

    from staticmap.pipeline.picture import raster_figure

    points, moving = street()
    points, _ = _shaped(points, np.zeros((1, 3)), (0.2, 3))
    figure = raster_figure([{"points": points, "moving": moving, "title": "tall"}])
    (x0, x1), (y0, y1) = figure.axes[0].get_xlim(), figure.axes[0].get_ylim()
    plt.close(figure)
    assert x0 <= points[:, 0].min() and points[:, 0].max() <= x1
    assert y0 <= points[:, 1].min() and points[:, 1].max() <= y1
