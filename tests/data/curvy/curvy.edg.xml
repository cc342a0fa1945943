<edges>
    <!-- a short straight, a junction, then a bend of about 300 m; a lane ends after it -->
    <edge id="straight" from="a" to="b" numLanes="3" speed="20" width="3.2"/>
    <edge id="bend" from="b" to="c" numLanes="3" speed="20" width="3.2" shape="80,0 200,10 300,80 380,250"/>
    <edge id="narrow" from="c" to="d" numLanes="2" speed="20" width="3.2"/>
</edges>
