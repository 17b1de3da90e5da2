from rgg_ros.bench.conv_kernel_bench import bench_conv_kernels, format_rows


def test_each_shape_is_timed_with_both_kernels_and_names_the_one_fast_inference_picks():
    rows = bench_conv_kernels(shapes=((8, 4, 4, 16), (1, 4, 4, 16), (8, 64, 64, 16)), repeats=1)
    assert [(r.no_grad_pick, r.grad_pick) for r in rows] == [("image", "im2col"), ("standard", "standard"),
                                                             ("image", "standard")]
    assert all(v > 0 for r in rows for v in (*r.no_grad_us, *r.grad_us))
    text = format_rows(rows)
    assert text.count("\n") == 3 and "(8, 64, 64, 16)" in text
