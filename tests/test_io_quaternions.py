"""The numpy rotation conversions equal scipy's, to the bit for matrices to quaternions."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from staticmap.io.quaternions import matrix_to_quaternion, quaternion_to_matrix


def test_matrix_to_quaternion_is_scipys_rule_bit_for_bit_including_half_turns():
    matrices = np.concatenate(
        [
            Rotation.random(5000, random_state=4).as_matrix(),
            np.eye(3)[None],
            np.diag([1.0, -1, -1])[None],
            np.diag([-1.0, 1, -1])[None],
            np.diag([-1.0, -1, 1])[None],
        ]
    )
    np.testing.assert_array_equal(
        matrix_to_quaternion(matrices), Rotation.from_matrix(matrices).as_quat()
    )
    assert matrix_to_quaternion(np.eye(3)).shape == (4,)


def test_quaternion_to_matrix_normalises_and_inverts_the_other_way():
    quaternions = Rotation.random(500, random_state=5).as_quat() * 2.5
    matrices = quaternion_to_matrix(quaternions)
    np.testing.assert_allclose(matrices, Rotation.from_quat(quaternions).as_matrix(), atol=1e-14)
    np.testing.assert_allclose(
        quaternion_to_matrix(matrix_to_quaternion(matrices)), matrices, atol=1e-14
    )
    with pytest.raises(ValueError, match="norm 0"):
        quaternion_to_matrix(np.zeros(4))
