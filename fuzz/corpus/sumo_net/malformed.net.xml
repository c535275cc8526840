<?xml version="1.0" encoding="UTF-8"?>
<net version="1.9">
    <edge id="AB" from="A" to="B">
        <lane id="AB_0" index="0" shape="0,0 10,0"
    </edge>
