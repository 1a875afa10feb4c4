"""Conditioning of the n-sample and longer lifted input matrices of examples/test16.toml,
realization-independently (eigen coordinates, rows equilibrated), built as a cascade of
first/second-order sections so that no high-degree polynomial is ever formed.

Diagnostic for issue 5: our controllable-canonical route reports the 16-sample lift as
singular, while the plant itself admits a solvable one. Usage: python3 scripts/reachability_conditioning.py
(needs numpy and scipy)."""
import numpy as np, scipy.signal as sg, scipy.linalg as la
zc=[(-15,499.77),(-30,999.55),(-48,1599.28),(-69,2298.96)]
pc=[(-6,299.94),(-14,699.86),(-24,1199.76),(-38,1899.62),(-54,2699.46),(-72,3599.28)]
secs=[([180,400],[0,-30])]
for i in range(6):
    zz=[complex(*zc[i]),np.conj(complex(*zc[i]))] if i<4 else []
    secs.append((zz,[complex(*pc[i]),np.conj(complex(*pc[i]))]))
secs.append(([],[-1e4,-5e3]))
A=np.zeros((0,0));B=np.zeros((0,1));C=np.zeros((1,0));D=np.ones((1,1))
for z,p in secs:
    a,b,c,d=sg.zpk2ss(z,p,1.0)
    # series: x' = [A 0; b C  a] ..., new output c x2 + d (C x1 + D u)
    n1=A.shape[0];n2=a.shape[0]
    A=np.block([[A,np.zeros((n1,n2))],[b@C,a]]); B=np.vstack([B,b@D]); C=np.hstack([d@C,c]); D=d@D
n=A.shape[0]; print("order",n)
w,V=la.eig(A)
for Ts in [4e-4,1e-3,2e-3]:
  M=np.zeros((n+1,n+1)); M[:n,:n]=A*Ts; M[:n,n:]=B*Ts
  E=la.expm(M); Ad=E[:n,:n]; Bd=E[:n,n:]
  for m in [16,24,32,48,64]:
    R=np.hstack([np.linalg.matrix_power(Ad,m-1-j)@Bd for j in range(m)])
    Rm=np.linalg.solve(V,R)
    Rm=Rm/np.linalg.norm(Rm,axis=1,keepdims=True)
    s=np.linalg.svd(Rm,compute_uv=False)
    print(Ts, m, "%.3e"%(s[0]/s[-1]))
