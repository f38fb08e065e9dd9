# %% [markdown]
# # Looking at a run in ParaView (pvpython)
# Opens a gelfem time series (fields.pvd, particles.xdmf, ...) by its absolute path, goes to
# the last time, warps the mesh by the displacement (if the file has one) and colours it by a
# field, then saves a PNG and prints what it read (arrays, time steps, range of the field,
# bounds of the warped mesh), so that a script can check it.
#
#     xvfb-run -a -s "-screen 0 1024x768x24" pvpython demos/paraview_view.py \
#         out/swelling/fields.pvd "c_Na [mol/m^3]" out/swelling/paraview.png
# (Debian's ParaView needs an X server; xvfb-run provides one. apt: paraview python3-paraview xvfb)

# %%
import json
import os
import sys

from paraview import simple as pv


def main(path, field, png):
    path = os.path.abspath(path)
    reader = pv.OpenDataFile(path)
    reader.UpdatePipeline()
    times = list(reader.TimestepValues) if reader.TimestepValues else [0.0]
    last = times[-1]
    source = reader
    merged = pv.MergeBlocks(Input=reader)
    merged.UpdatePipeline(last)
    raw = pv.servermanager.Fetch(merged)  # the arrays as VTK sees them at the last time
    pd = raw.GetPointData()
    point_arrays = sorted(pd.GetArrayName(k) for k in range(pd.GetNumberOfArrays()))
    warped = "displacement [m]" in point_arrays
    if warped:
        source = pv.WarpByVector(Input=reader, Vectors=["POINTS", "displacement [m]"], ScaleFactor=1.0)
    source.UpdatePipeline(last)
    view = pv.CreateRenderView()
    view.ViewSize = [900, 700]
    view.ViewTime = last
    display = pv.Show(source, view)
    pv.ColorBy(display, ("POINTS", field))
    display.RescaleTransferFunctionToDataRange(True)
    display.SetScalarBarVisibility(view, True)
    zmin, zmax = raw.GetBounds()[4:6]
    if zmax > zmin:  # 3D: look at the cube from a corner
        view.CameraPosition = [1.0, 0.8, 1.2]
        view.CameraViewUp = [0.0, 0.0, 1.0]
    else:
        view.InteractionMode = "2D"
    pv.ResetCamera(view)
    pv.SaveScreenshot(os.path.abspath(png), view, ImageResolution=[900, 700])
    data = pv.servermanager.Fetch(pv.MergeBlocks(Input=source))
    array = data.GetPointData().GetArray(field)
    if array is None:
        raise SystemExit(f"{path}: no point array {field!r}; it has {point_arrays}")
    rng = array.GetRange()
    bounds = data.GetBounds()
    print(
        json.dumps(
            {
                "file": path,
                "times": len(times),
                "last_time": last,
                "point_arrays": point_arrays,
                "warped": warped,
                "field": field,
                "range": list(rng),
                "bounds": list(bounds),
                "points": data.GetNumberOfPoints(),
            }
        )
    )


if __name__ == "__main__":
    main(*sys.argv[1:4])
