"""The model's own wavefield: the same sources, dispersion and alpha as the force; its wavelength and decay."""

import argparse
import math

import numpy as np
import pytest
from scipy.optimize import brentq
from spinner_common.verbs import CliError
from spinner_sim.cli import WavefieldVerb
from spinner_sim.geometry import point_mass_g
from spinner_sim.params import Drive, SimParams, Spinner
from spinner_sim.wave_force import PointSourceForce
from spinner_sim.wavefield import SourceKernel, compute_wavefield

REF = SimParams()
ONE_SPINNER = SimParams(spinners=(Spinner(position_mm=(0.0, 0.0), theta0_rad=0.3),))


def inviscid_wavenumber_per_mm(params: SimParams) -> float:
    """K of omega^2 = g K + sigma K^3 / rho (deep-water capillary-gravity waves, no viscosity), 1/mm."""
    fl, omega = params.fluid, 2.0 * math.pi * params.drive.frequency_hz
    return brentq(lambda k: fl.g_mm_s2 * k + fl.sigma_g_s2 * k**3 / fl.rho_g_mm3 - omega**2, 1e-3, 100.0)


def test_the_heights_gradient_is_the_force_of_wave_force():
    # F_ij = <m zddot grad h> with zddot = -alpha gamma cos(omega t): F = -(m alpha gamma / 2) Re dG/dr
    kernel = SourceKernel(REF)
    m = point_mass_g(REF.inertia_g_mm2)
    force = PointSourceForce(f_hz=REF.drive.frequency_hz, gamma_g=REF.drive.gamma_g, point_mass_g=m)
    r, h = np.linspace(1.0, 60.0, 25), 1e-4
    slope = (kernel.height_mm(r + h) - kernel.height_mm(r - h)).real / (2 * h)
    np.testing.assert_allclose(-0.5 * m * REF.alpha * kernel.drive.gamma_mm_s2 * slope, force.exact(r),
                               rtol=1e-6, atol=1e-9 * np.abs(force.exact(r)).max())


def test_the_laplacian_is_that_of_the_height():
    kernel = SourceKernel(REF)
    r, h = np.array([0.7, 2.0, 6.0, 25.0]), 1e-3
    g = kernel.height_mm
    numeric = (g(r + h) - 2 * g(r) + g(r - h)) / h**2 + (g(r + h) - g(r - h)) / (2 * h * r)
    np.testing.assert_allclose(kernel.laplacian_per_mm(r), numeric, rtol=2e-6)


def phase_wavelength_mm(x_mm: np.ndarray, height: np.ndarray) -> float:
    """2 pi over the rate at which the phase of H falls along x (H ~ e^{-i k r})."""
    return 2 * math.pi / -np.polyfit(x_mm, np.unwrap(np.angle(height)), 1)[0]


@pytest.mark.parametrize("f_hz", [70.0, 90.0])
def test_the_wavelength_follows_the_dispersion_relation(f_hz):
    params = ONE_SPINNER.replace(drive=Drive(f_hz, 1.6))
    kernel = SourceKernel(params)
    inviscid = 2 * math.pi / inviscid_wavenumber_per_mm(params)
    r = np.arange(15.0, 45.0, 0.02)
    one_source = phase_wavelength_mm(r, kernel.height_mm(r))
    assert one_source == pytest.approx(kernel.wavelength_mm, rel=2e-3)
    assert inviscid < one_source < 1.015 * inviscid  # viscosity lengthens the wave by < 1.5 %
    x = np.arange(30.0, 70.0, 0.02)  # beyond the spinner's near field, before the algebraic tail
    spinner = phase_wavelength_mm(x, compute_wavefield(params, x, np.array([0.0])).height_mm[0])
    assert spinner == pytest.approx(kernel.wavelength_mm, rel=1e-2)


def test_a_source_decays_like_its_outgoing_hankel_wave():
    kernel = SourceKernel(REF)
    r = np.array([10.0, 20.0, 40.0, 80.0])
    rest = (kernel.height_mm(r) - kernel.far_field_mm(r)) / kernel.amplitude_mm
    # what is left of the other roots cancels to (2/pi) / (k_c r)^3 (sum_p k_p^j / P'(k_p) = 0, j <= 2)
    np.testing.assert_allclose(rest * (kernel.k_c_per_mm * r) ** 3, 2 / math.pi, rtol=0.02)
    # and the Hankel wave decays as e^{-r / L} / sqrt(r), L = 1 / (k_c |Im k|)
    far = np.linspace(20.0, 60.0, 41)
    envelope = np.log(np.abs(kernel.height_mm(far)) * np.sqrt(far))
    assert -1 / np.polyfit(far, envelope, 1)[0] == pytest.approx(kernel.decay_length_mm, rel=0.01)


def test_a_spinners_field_is_its_sources_hankel_waves_far_away():
    from spinner_sim.wavefield import source_positions_mm

    kernel = SourceKernel(ONE_SPINNER)
    x = np.arange(20.0, 50.0, 0.5)
    field = compute_wavefield(ONE_SPINNER, x, np.array([0.0])).height_mm[0]
    sources = source_positions_mm(ONE_SPINNER)
    r = [np.hypot(x - sx, sy) for sx, sy in sources]
    tail = kernel.amplitude_mm * 2 / math.pi  # the algebraic rest of each source, as for one source above
    expected = sum(kernel.far_field_mm(rj) + tail / (kernel.k_c_per_mm * rj) ** 3 for rj in r)
    np.testing.assert_allclose(field, expected, rtol=1e-3, atol=1e-4 * np.abs(expected).max())


def test_the_reference_field_is_microns_and_vanishes_without_drive():
    x, y = np.linspace(-25, 25, 101), np.linspace(-10, 10, 41)
    field = compute_wavefield(REF, x, y)
    bath = np.abs(field.height_mm[~field.inside_spinner])
    assert 10e-3 < bath.max() < 100e-3  # tens of um next to the bodies
    ring = np.abs(np.hypot(*np.meshgrid(x + 14.0, y)) - 10.0) < 0.3
    assert 2e-3 < np.abs(field.height_mm[ring]).mean() < 20e-3  # "of the order of 10 um" at 10 mm (Appendix B)
    assert field.capillary_wavelength_mm == pytest.approx(3.5625, abs=1e-3)
    flat = compute_wavefield(REF.replace(drive=Drive(90.0, 0.0)), x, y)
    assert np.abs(flat.height_mm).max() == 0.0


def run(argv):
    parser = argparse.ArgumentParser()
    verb = WavefieldVerb()
    verb.add_arguments(parser)
    return verb.main(parser.parse_args(argv))


def test_wavefield_writes_the_picture_and_the_arrays_with_units(tmp_path, capsys):
    out = tmp_path / "wave.png"
    assert run(["--f-hz", "90", "--gamma-g", "1.6", "--d-mm", "28", "--theta0", "0,0.8", "--step-mm", "0.25",
                "--phase-rad", "0.5", "--out", str(out)]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"
    arrays = np.load(tmp_path / "wave.npz")
    assert {"x_mm", "y_mm", "height_um", "amplitude_um", "inside_spinner", "wavelength_mm"} <= set(arrays.files)
    assert arrays["height_um"].shape == (arrays["y_mm"].size, arrays["x_mm"].size)
    assert float(arrays["phase_rad"]) == 0.5 and float(arrays["frequency_hz"]) == 90.0
    assert np.all(np.abs(arrays["height_um"]) <= arrays["amplitude_um"] + 1e-9)
    assert arrays["inside_spinner"].any() and "wrote" in capsys.readouterr().out.splitlines()[-1]


@pytest.mark.parametrize("argv, message", [
    (["--step-mm", "0"], "--step-mm"),
    (["--extent-mm", "1,0,0,1"], "--extent-mm"),
    (["--theta0", "0.1"], "--theta0"),
    (["--d-mm", "-3"], "--d-mm"),
])
def test_wavefield_rejects_bad_options_before_computing(tmp_path, argv, message):
    with pytest.raises(CliError, match=message):
        run([*argv, "--out", str(tmp_path / "w.png")])
    assert not (tmp_path / "w.png").exists()
