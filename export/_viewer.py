"""A 3-D view of meshes for an HTML page: the meshes embedded, a small viewer bundled.

No network and no library: the vertices go into the page quantised to 16 bits over
the parts' bounding box (a 20 mm part to 0.3 um), base64 in a ``data-`` attribute,
and about 60 lines of script draw them on a canvas (flat shading, back faces culled,
triangles painted far to near; x right, z up, the eye on -y turned by a yaw about z
and a pitch about x) and turn them with the pointer. The same meshes give
the same bytes.
"""

from __future__ import annotations

import base64
import html
import json
from dataclasses import dataclass

import numpy as np

from ._errors import ExportParameterError

__all__ = ["mesh_viewer", "viewer_data"]

#: part colours in turn (RGB 0-255)
_COLOURS = ((150, 160, 190), (210, 170, 110), (120, 150, 120), (120, 130, 150), (190, 120, 120))
_MAX_TRIANGLES = 200_000  # a page stays small enough to open: about 2.4 MB of base64

_SCRIPT = """(function(){
const c=document.getElementById(%(id)s),g=c.getContext('2d');
const d=JSON.parse(c.dataset.parts),lo=d.lo,hi=d.hi;
function u16(s){const b=atob(s),a=new Uint8Array(b.length);
for(let i=0;i<b.length;i++)a[i]=b.charCodeAt(i);const v=new DataView(a.buffer),
o=new Uint16Array(a.length/2);for(let i=0;i<o.length;i++)o[i]=v.getUint16(2*i,true);return o;}
const parts=d.parts.map(p=>{const q=u16(p.v),v=new Float64Array(q.length);
for(let i=0;i<q.length;i++){const k=i%%3;v[i]=lo[k]+q[i]/65535*(hi[k]-lo[k]);}
return {v:v,t:u16(p.t),rgb:p.rgb};});
const cx=(lo[0]+hi[0])/2,cy=(lo[1]+hi[1])/2,cz=(lo[2]+hi[2])/2;
const size=Math.hypot(hi[0]-lo[0],hi[1]-lo[1],hi[2]-lo[2])||1;
let yaw=d.yaw,pitch=d.pitch,zoom=1,drag=null;
function draw(){const w=c.width,h=c.height,s=zoom*0.9*Math.min(w,h)/size;
const cyw=Math.cos(yaw),syw=Math.sin(yaw),cp=Math.cos(pitch),sp=Math.sin(pitch);
const tris=[];g.fillStyle='#fff';g.fillRect(0,0,w,h);
for(const p of parts){const v=p.v,n=v.length/3,X=new Float64Array(n),Y=new Float64Array(n),
Z=new Float64Array(n);for(let i=0;i<n;i++){const x=v[3*i]-cx,y=v[3*i+1]-cy,z=v[3*i+2]-cz;
const x1=cyw*x-syw*y,y1=syw*x+cyw*y;X[i]=x1;Y[i]=cp*z+sp*y1;Z[i]=sp*z-cp*y1;}
const t=p.t;for(let k=0;k<t.length;k+=3){const a=t[k],b=t[k+1],e=t[k+2];
const ux=X[b]-X[a],uy=Y[b]-Y[a],uz=Z[b]-Z[a],vx=X[e]-X[a],vy=Y[e]-Y[a],vz=Z[e]-Z[a];
const nx=uy*vz-uz*vy,ny=uz*vx-ux*vz,nz=ux*vy-uy*vx,l=Math.hypot(nx,ny,nz)||1;
if(nz<=0)continue;const sh=0.3+0.7*Math.abs(-0.2*nx+0.15*ny+0.968*nz)/l;
tris.push([Z[a]+Z[b]+Z[e],X[a],Y[a],X[b],Y[b],X[e],Y[e],p.rgb,sh]);}}
tris.sort((p,q)=>p[0]-q[0]);
for(const r of tris){const k=r[7],sh=r[8];g.fillStyle='rgb('+Math.round(k[0]*sh)+','+
Math.round(k[1]*sh)+','+Math.round(k[2]*sh)+')';g.strokeStyle=g.fillStyle;g.beginPath();
g.moveTo(w/2+s*r[1],h/2-s*r[2]);g.lineTo(w/2+s*r[3],h/2-s*r[4]);g.lineTo(w/2+s*r[5],h/2-s*r[6]);
g.closePath();g.fill();g.stroke();}c.dataset.drawn=String(tris.length);}
c.addEventListener('pointerdown',e=>{drag=[e.clientX,e.clientY];c.setPointerCapture(e.pointerId);});
c.addEventListener('pointerup',()=>{drag=null;});
c.addEventListener('pointermove',e=>{if(!drag)return;yaw+=(e.clientX-drag[0])*0.01;
pitch+=(e.clientY-drag[1])*0.01;drag=[e.clientX,e.clientY];draw();});
c.addEventListener('wheel',e=>{e.preventDefault();zoom*=Math.exp(-e.deltaY*0.001);draw();},
{passive:false});draw();})();"""


@dataclass(frozen=True, eq=False)
class ViewMesh:
    """A mesh to look at: its vertices and triangles, as the viewer takes them.

    Unchecked (the print files are meshed and checked by :func:`export.export_parts`);
    a ``trimesh.Trimesh`` serves the viewer as well. Kept apart from trimesh so that a
    page of meshes read back from a cache does not import it (about 0.9 s).

    Parameters
    ----------
    vertices : ndarray of shape (n, 3), mm
    faces : ndarray of shape (m, 3) of int
        Indices into ``vertices``, a triangle each.

    Examples
    --------
    >>> import numpy as np, export
    >>> m = export.ViewMesh(np.eye(3), np.array([[0, 1, 2]]))
    >>> export.viewer_data({"triangle": m})["hi"]
    [1.0, 1.0, 1.0]
    """

    vertices: np.ndarray
    faces: np.ndarray


def _arrays(name, m) -> tuple[np.ndarray, np.ndarray]:
    """A part's vertices (n, 3) and triangles (m, 3), checked: the viewer's input."""
    try:
        v = np.asarray(m.vertices, dtype=float)
        f = np.asarray(m.faces)
    except (AttributeError, TypeError, ValueError) as err:
        raise ExportParameterError(
            f"part {name!r} must have vertices (n, 3) in mm and faces (m, 3) of indices"
        ) from err
    v = v.reshape(0, 3) if v.size == 0 else v
    f = f.reshape(0, 3).astype(int) if f.size == 0 else f
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3 or f.dtype.kind not in "iu":
        raise ExportParameterError(
            f"part {name!r} has vertices of shape {v.shape} and faces of shape {f.shape} "
            f"({f.dtype}); the viewer takes (n, 3) in mm and (m, 3) of indices"
        )
    if f.size and (f.min() < 0 or f.max() >= len(v)):
        bad = int(f.min() if f.min() < 0 else f.max())
        raise ExportParameterError(
            f"part {name!r} has a triangle's vertex index {bad} outside its {len(v)} vertices"
        )
    return v, f


def _bounds(v: np.ndarray, f: np.ndarray) -> np.ndarray | None:
    """(2, 3): the lowest and highest corner of the vertices the triangles ``f`` use."""
    if f.size == 0:
        return None
    used = v[f.ravel()]
    return np.array([used.min(axis=0), used.max(axis=0)])


def _b64_u16(a: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(a, dtype="<u2").tobytes()).decode("ascii")


def viewer_data(meshes: dict, yaw: float = -0.6, pitch: float = -0.5) -> dict:
    """What the viewer embeds: the parts' bounding box and each part's mesh.

    Per part its vertices quantised to 16 bits over that box and its triangles (both
    base64, little-endian), and its colour.

    Parameters
    ----------
    meshes : dict of str to ViewMesh or trimesh.Trimesh
        mm.
    yaw, pitch : float, rad
        The first view.

    Returns
    -------
    dict
        ``lo``, ``hi`` (the box, mm), ``yaw``, ``pitch`` and ``parts``.

    Examples
    --------
    >>> import trimesh, export
    >>> v = export.viewer_data({"cube": trimesh.creation.box((2, 2, 2))})
    >>> v["lo"], v["hi"], [p["name"] for p in v["parts"]]
    ([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0], ['cube'])
    """
    if not meshes:
        raise ExportParameterError("meshes is empty: nothing to show")
    arrays = {name: _arrays(name, m) for name, m in meshes.items()}
    n_tri = sum(len(f) for _, f in arrays.values())
    if n_tri > _MAX_TRIANGLES:
        raise ExportParameterError(
            f"meshes have {n_tri} triangles; the viewer embeds at most {_MAX_TRIANGLES} "
            "(mesh them coarser)"
        )
    boxes = [b for b in (_bounds(v, f) for v, f in arrays.values()) if b is not None]
    if not boxes:
        raise ExportParameterError("meshes have no triangles: nothing to show")
    lo = np.min([b[0] for b in boxes], axis=0)
    hi = np.max([b[1] for b in boxes], axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    parts = []
    for k, (name, (v, f)) in enumerate(arrays.items()):
        if len(v) > 65535:
            raise ExportParameterError(f"part {name!r} has {len(v)} vertices; at most 65535")
        # (clipped: a vertex that no triangle uses may lie outside the box)
        q = np.clip(np.rint((v - lo) / span * 65535), 0, 65535).astype(np.uint16)
        parts.append(
            {
                "name": str(name),
                "rgb": list(_COLOURS[k % len(_COLOURS)]),
                "v": _b64_u16(q.ravel()),
                "t": _b64_u16(f.ravel()),
            }
        )
    return {
        "lo": [round(float(v), 6) for v in lo],
        "hi": [round(float(v), 6) for v in lo + span],
        "yaw": yaw,
        "pitch": pitch,
        "parts": parts,
    }


def mesh_viewer(
    meshes: dict,
    element_id: str = "view3d",
    width: int = 640,
    height: int = 420,
    yaw: float = -0.6,
    pitch: float = -0.5,
) -> str:
    """An HTML fragment that shows ``meshes`` (name -> trimesh.Trimesh, mm) in 3-D.

    Self-contained (no network, no library), deterministic (the same meshes give the
    same bytes). Drag to turn, wheel to zoom. ``yaw``/``pitch`` (rad) set the first
    view; a negative pitch looks from below (a finger's membrane side). Once drawn the
    canvas carries ``data-drawn`` = the triangles painted.

    Parameters
    ----------
    meshes : dict of str to ViewMesh or trimesh.Trimesh
        mm.
    element_id : str
        The canvas's id.
    width, height : int, px
    yaw, pitch : float, rad

    Returns
    -------
    str
        A ``<figure>`` with the canvas and its script.

    Examples
    --------
    >>> import trimesh, export
    >>> html = export.mesh_viewer({"cube": trimesh.creation.box((2, 2, 2))})
    >>> html.startswith('<figure><canvas id="view3d"'), "http" in html
    (True, False)
    """
    if not element_id.replace("-", "").replace("_", "").isalnum():
        raise ExportParameterError(f"element_id={element_id!r} must be letters, digits, - or _")
    data = json.dumps(viewer_data(meshes, yaw, pitch), separators=(",", ":"))
    names = ", ".join(html.escape(str(n)) for n in meshes)
    return (
        f'<figure><canvas id="{element_id}" width="{int(width)}" height="{int(height)}" '
        f'style="border:1px solid #ccc;touch-action:none" data-parts="{html.escape(data)}">'
        f'</canvas><figcaption class="note">{names}: drag to turn, wheel to zoom.'
        f"</figcaption><script>{_SCRIPT % {'id': json.dumps(element_id)}}</script></figure>"
    )
