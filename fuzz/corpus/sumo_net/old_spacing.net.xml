<?xml version="1.0" encoding="UTF-8"?>
<!-- A pre-1.0 net (version 0.13): lanes carry no width and sit 3.3 m apart, as in the Bologna
     nets. Two edges of two lanes each, opposite directions along y = 0. No CRS ("!"). -->
<net version="0.13">
    <location netOffset="0.00,-207.06" convBoundary="0.00,-6.60,100.00,6.60" origBoundary="0.00,0.00,100.00,13.20" projParameter="!"/>
    <edge id="AB" from="A" to="B" priority="1">
        <lane id="AB_0" index="0" speed="13.89" length="100.00" shape="0.00,-4.95 100.00,-4.95"/>
        <lane id="AB_1" index="1" speed="13.89" length="100.00" shape="0.00,-1.65 100.00,-1.65"/>
    </edge>
    <edge id="BA" from="B" to="A" priority="1">
        <lane id="BA_0" index="0" speed="13.89" length="100.00" shape="100.00,4.95 0.00,4.95"/>
        <lane id="BA_1" index="1" speed="13.89" length="100.00" shape="100.00,1.65 0.00,1.65"/>
    </edge>
    <junction id="A" type="dead_end" x="0.00" y="0.00" incLanes="BA_0 BA_1" intLanes="" shape="0.00,6.60 0.00,-6.60"/>
    <junction id="B" type="dead_end" x="100.00" y="0.00" incLanes="AB_0 AB_1" intLanes="" shape="100.00,-6.60 100.00,6.60"/>
</net>
