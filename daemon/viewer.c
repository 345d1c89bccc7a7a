/* viewer.c - the HTML/JavaScript viewer served at GET / (see viewer.h). */
#include "viewer.h"

#include "hand.h"

static const char *const page_head =
    "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
    "<title>shigusa viewer</title>\n"
    "<style>body{font-family:sans-serif;margin:1.5em;background:#fbfaf7;color:#222}"
    "input{font-size:1.1em}#labels{width:22em}button{font-size:1.1em}canvas{background:#fff;"
    "border:1px solid #ccc;display:block;margin-top:1em}#status{color:#555;margin-top:.5em}"
    "</style></head><body>\n<h1>shigusa</h1>\n"
    "<form id=\"f\"><input id=\"labels\" value=\"g 1 c 3 4 p\" aria-label=\"labels\"> "
    "<label>speed <input id=\"speed\" value=\"1\" style=\"width:3em\"></label> "
    "<label><input type=\"checkbox\" id=\"gv\"> GV</label> "
    "<button>Generate</button></form>\n<div id=\"status\">type labels, press Generate</div>\n"
    "<canvas id=\"c\" width=\"520\" height=\"560\"></canvas>\n<script>\n";

static const char *const page_script =
    "const cv=document.getElementById('c'),cx=cv.getContext('2d');\n"
    "const colors=['#c8553d','#2e86ab','#3c9d5d','#8e5ea2','#d4a017'];\n"
    "function rot(z,x,y){const d=Math.PI/180,cz=Math.cos(z*d),sz=Math.sin(z*d),cX=Math.cos(x*d),"
    "sX=Math.sin(x*d),cy=Math.cos(y*d),sy=Math.sin(y*d);return[cz*cy-sz*sX*sy,-sz*cX,cz*sy+sz*sX*cy,"
    "sz*cy+cz*sX*sy,cz*cX,sz*sy-cz*sX*cy,-cX*sy,sX,cX*cy];}\n"
    "function mul(a,b){const r=[];for(let i=0;i<3;i++)for(let j=0;j<3;j++)r.push(a[3*i]*b[j]+"
    "a[3*i+1]*b[3+j]+a[3*i+2]*b[6+j]);return r;}\n"
    "function app(m,v,p){return[p[0]+m[0]*v[0]+m[1]*v[1]+m[2]*v[2],p[1]+m[3]*v[0]+m[4]*v[1]+m[5]*v[2],"
    "p[2]+m[6]*v[0]+m[7]*v[1]+m[8]*v[2]];}\n"
    "/* forward kinematics, as core/hand.c: R = Rz Rx Ry, child = parent + R_parent offset */\n"
    "function fk(a){const pts=[[0,0,0]];for(let f=0;f<5;f++){let R=[1,0,0,0,1,0,0,0,1],p=pts[0];"
    "for(let k=0;k<3;k++){const j=3*f+k;p=app(R,SK.joints[j],p);pts.push(p);"
    "R=mul(R,rot(a[3*j],a[3*j+1],a[3*j+2]));}pts.push(app(R,SK.tips[f],p));}return pts;}\n"
    "function proj(p){const yw=25*Math.PI/180,pt=-20*Math.PI/180,x=p[0],y=p[1]-95,z=p[2];"
    "const x1=Math.cos(yw)*x+Math.sin(yw)*z,z1=-Math.sin(yw)*x+Math.cos(yw)*z;"
    "const y2=Math.cos(pt)*y-Math.sin(pt)*z1,z2=Math.sin(pt)*y+Math.cos(pt)*z1,d=420-z2,F=900;"
    "return[260+F*x1/d,270-F*y2/d,d];}\n"
    "function draw(a,label){const P=fk(a).map(proj);cx.clearRect(0,0,cv.width,cv.height);"
    "const prims=[];for(let q=1;q<P.length;q++){const par=(q-1)%4==0?0:q-1;"
    "prims.push([ (P[q][2]+P[par][2])/2,0,par,q,Math.floor((q-1)/4)]);"
    "prims.push([P[q][2]-0.5,1,q,q,Math.floor((q-1)/4)]);}prims.push([P[0][2],1,0,0,-1]);"
    "prims.sort((u,v)=>v[0]-u[0]);for(const [dz,kind,i,j,f] of prims){const k=900/P[i][2];"
    "if(kind==0){cx.strokeStyle='#3a3a3a';cx.lineWidth=11*k;cx.lineCap='round';cx.beginPath();"
    "cx.moveTo(P[i][0],P[i][1]);cx.lineTo(P[j][0],P[j][1]);cx.stroke();cx.strokeStyle='#f3efe8';"
    "cx.lineWidth=6*k;cx.beginPath();cx.moveTo(P[i][0],P[i][1]);cx.lineTo(P[j][0],P[j][1]);"
    "cx.stroke();}else{cx.fillStyle=f<0?'#777':colors[f];cx.beginPath();"
    "cx.arc(P[i][0],P[i][1],7*k,0,2*Math.PI);cx.fill();}}"
    "cx.fillStyle='#333';cx.font='16px sans-serif';cx.fillText(label,12,24);}\n"
    "let timer=null;\n"
    "document.getElementById('f').onsubmit=async e=>{e.preventDefault();"
    "const st=document.getElementById('status');st.textContent='generating...';"
    "const body={labels:document.getElementById('labels').value,"
    "speed:parseFloat(document.getElementById('speed').value)||1,"
    "gv:document.getElementById('gv').checked,precision:2};"
    "let r,j;try{r=await fetch('/v1/synthesize',{method:'POST',headers:{'Content-Type':"
    "'application/json'},body:JSON.stringify(body)});j=await r.json();}"
    "catch(err){st.textContent='request failed: '+err;return;}"
    "if(!r.ok){st.textContent=j.detail||('error '+r.status);return;}"
    "st.textContent=j.frames+' frames, '+j.seconds+' s, model '+j.model;"
    "if(timer)clearInterval(timer);let t=0;timer=setInterval(()=>{"
    "const s=j.segments.find(s=>t>=s.first&&t<=s.last);draw(j.angles[t],(s?s.label:'')+"
    "'  frame '+t);t=(t+1)%j.frames;},1000/j.fps);};\n"
    "draw(new Array(45).fill(0),'rest pose');document.getElementById('f').requestSubmit();\n"
    "</script></body></html>\n";

int shg_viewer_page(shg_dbuf *out)
{
    const shg_skeleton *sk = shg_skeleton_default();
    shg_dbuf_puts(out, page_head);
    shg_dbuf_puts(out, "const SK={joints:[");
    for (int j = 0; j < SHG_NJOINTS; j++)
        shg_dbuf_printf(out, "%s[%g,%g,%g]", j ? "," : "", sk->joint_offset[j][0],
                        sk->joint_offset[j][1], sk->joint_offset[j][2]);
    shg_dbuf_puts(out, "],tips:[");
    for (int f = 0; f < SHG_NFINGERS; f++)
        shg_dbuf_printf(out, "%s[%g,%g,%g]", f ? "," : "", sk->tip_offset[f][0],
                        sk->tip_offset[f][1], sk->tip_offset[f][2]);
    shg_dbuf_puts(out, "]};\n");
    shg_dbuf_puts(out, page_script);
    return out->status ? -1 : 0;
}
